"""`python -m sandquake ...` and the `sandquake` console script: the command line of the Rust
binary (run, check, export, convergence, bench), from the installed package, and `sweep`
(parameter sweeps on Dask, this package's own):

    sandquake sweep CASE --set motion.amplitude=1.5,3.0 --set water.permeability_open=1e3,3e4
        [--output-dir DIR] [--until T] [--scheduler ADDRESS]
"""

import argparse
import sys

from ._native import cli


def sweep_main(argv) -> int:
    from ._toml import read_value
    from .sweep import sweep

    ap = argparse.ArgumentParser(prog="sandquake sweep", description="Runs every combination of case settings on Dask and prints the table.")
    ap.add_argument("case")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2", help="a dotted case key and its values (repeat for more keys)")
    ap.add_argument("--output-dir", default=".")
    ap.add_argument("--until", type=float, default=None, help="s: shorten every run")
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler's address (default: a local cluster of two processes)")
    a = ap.parse_args(argv)
    grid = {}
    for item in a.set:
        key, sep, values = item.partition("=")
        if not sep or not values:
            ap.error(f"--set {item!r}: write KEY=V1,V2")
        grid[key] = [read_value(v) for v in values.split(",")]
    client = None
    if a.scheduler:
        from distributed import Client

        client = Client(a.scheduler)
    table = sweep(a.case, grid, client=client, output_dir=a.output_dir, until=a.until)
    print(table.to_string(index=False))
    table.to_csv(f"{a.output_dir}/sweep.csv", index=False)
    return 0 if (table["status"] != "failed").all() else 1


def main() -> None:
    import signal

    # the command is Rust's: Ctrl-C ends it as in the binary (`run` closes its file first),
    # not a Python handler that would wait for the command to return
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if len(sys.argv) > 1 and sys.argv[1] == "sweep":
        sys.exit(sweep_main(sys.argv[2:]))
    sys.exit(cli(["sandquake", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
