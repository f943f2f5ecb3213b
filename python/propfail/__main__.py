"""`python -m propfail <command>`: the same as the `propfail` console script (`propfail.cli`)."""

import sys

from .cli import COMMANDS, main  # noqa: F401  (the names this module has always had)

if __name__ == "__main__":
    sys.exit(main())
