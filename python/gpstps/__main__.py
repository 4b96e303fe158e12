"""`python -m gpstps ARGS`: the `stps` command line (`python -m gpstps --help`)."""

import sys

from . import _gpstps


def main() -> int:
    """Run `stps` with this process's arguments and return its exit code."""
    return _gpstps.cli(["python -m gpstps", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
