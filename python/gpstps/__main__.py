"""`python -m gpstps ARGS`: the `stps` command line (`python -m gpstps --help`), with the
Python environment types (`[env] type = "gymnasium"` and `"python"`) that only a Python
process can run."""

import sys

from . import _gpstps
from ._run import run_command


def main() -> int:
    """Run `stps` with this process's arguments and return its exit code."""
    try:
        return run_command(["python -m gpstps", *sys.argv[1:]])
    except _gpstps.GpstpsError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
