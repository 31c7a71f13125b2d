"""`python -m sandquake ...` and the `sandquake` console script: the command line of the Rust
binary (run, check, export, convergence, bench), from the installed package, and this
package's own `sweep` (parameter sweeps on Dask) and `scale` (a prototype's model case):

    sandquake sweep CASE --set motion.amplitude=1.5,3.0 --set water.permeability_open=1e3,3e4
        [--output-dir DIR] [--until T] [--scheduler ADDRESS]
    sandquake scale PROTOTYPE BASE_CASE --law centrifuge|iai|softened --out MODEL.toml [--water law|base] [--force]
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


def scale_main(argv) -> int:
    from .scale import LAWS, ScaleError, scale

    ap = argparse.ArgumentParser(prog="sandquake scale", description="Writes the model case of a prototype ground by a named similitude law and prints its groups beside the prototype's (docs/real-sand.md).")
    ap.add_argument("prototype", help="a TOML file with a [prototype] table (docs/cases.md)")
    ap.add_argument("base", help="the model ground's case: its packing, grains and contacts")
    ap.add_argument("--law", required=True, choices=list(LAWS), help="; ".join(f"{k}: {v}" for k, v in LAWS.items()))
    ap.add_argument("--out", required=True, help="the model case to write")
    ap.add_argument("--water", default="law", choices=["law", "base"], help="the law's fluid stiffness (default) or the base case's E_w")
    ap.add_argument("--force", action="store_true", help="replace an existing --out")
    a = ap.parse_args(argv)
    try:
        model = scale(a.prototype, a.base, a.law, a.out, water=a.water, overwrite=a.force)
    except ScaleError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {model.path} (law {a.law}, N = H_p / H_m = {model.geometric_factor:.4g})")
    print(model.table())
    return 0


def main() -> None:
    import signal

    # the command is Rust's: Ctrl-C ends it as in the binary (`run` closes its file first),
    # not a Python handler that would wait for the command to return
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if len(sys.argv) > 1 and sys.argv[1] == "sweep":
        sys.exit(sweep_main(sys.argv[2:]))
    if len(sys.argv) > 1 and sys.argv[1] == "scale":
        sys.exit(scale_main(sys.argv[2:]))
    sys.exit(cli(["sandquake", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
