"""A sweep over the shaking's amplitude on Dask, and its figure: the largest r_u of the small
loose ground against the amplitude, one line per permeability.

    python python/examples/sweep_amplitude.py [--until 0.5] [--out DIR] [--scheduler ADDRESS]

Runs `sandquake.sweep` on cases/ground/small_loose_sine.toml (a LocalCluster of two processes,
or the scheduler given), writes DIR/variant_NNN.h5, DIR/sweep.csv and DIR/sweep_amplitude.png.
Each variant of 0.5 s takes about four minutes on one core here.
"""

from __future__ import annotations

import argparse
import pathlib

from matplotlib.figure import Figure

import sandquake

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--until", type=float, default=0.5, help="s of each run")
    ap.add_argument("--out", default=str(ROOT / "target" / "sweep-amplitude"))
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--amplitudes", nargs="+", type=float, default=[1.5, 3.0, 4.5])
    ap.add_argument("--permeabilities", nargs="+", type=float, default=[1.0e3, 3.0e4], help="k1, 1/s (k2 kept)")
    a = ap.parse_args()
    client = None
    if a.scheduler:
        from distributed import Client

        client = Client(a.scheduler)
    table = sandquake.sweep(str(ROOT / "cases" / "ground" / "small_loose_sine.toml"), {"motion.amplitude": a.amplitudes, "water.permeability_open": a.permeabilities}, client=client, output_dir=a.out, until=a.until)
    print(table.to_string(index=False))
    table.to_csv(pathlib.Path(a.out) / "sweep.csv", index=False)
    fig = Figure(figsize=(6, 4.5))
    ax = fig.subplots()
    for k1, rows in table.groupby("water.permeability_open"):
        rows = rows.sort_values("motion.amplitude")
        ax.plot(rows["motion.amplitude"] / 9.81, rows["largest_r_u"], "o-", label=f"k1 = {k1:g} 1/s")
    ax.set_xlabel("amplitude (g)")
    ax.set_ylabel(f"largest r_u in {a.until:g} s")
    ax.legend()
    fig.tight_layout()
    fig.savefig(pathlib.Path(a.out) / "sweep_amplitude.png", dpi=110)


if __name__ == "__main__":
    main()
