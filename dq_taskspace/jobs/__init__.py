"""Jobs: Spec -> Result functions that the CLI, the scripts and users call (track, compare, ...)."""
