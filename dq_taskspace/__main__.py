"""``python -m dq_taskspace`` is the ``dq-taskspace`` command."""

import sys

from dq_taskspace.cli import main

if __name__ == "__main__":
    sys.exit(main())
