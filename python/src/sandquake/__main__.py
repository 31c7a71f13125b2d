"""`python -m sandquake ...` and the `sandquake` console script: the command line of the Rust
binary (run, check, convergence, bench), from the installed package."""

import sys

from ._native import cli


def main() -> None:
    sys.exit(cli(["sandquake", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
