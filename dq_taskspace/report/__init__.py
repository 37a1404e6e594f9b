"""Reports: JSON, tables and Markdown written from job results."""
