"""``python -m ibsr``: the same as the ``ibsr`` console script."""

import sys

from ibsr.cli import main

if __name__ == "__main__":
    sys.exit(main())
