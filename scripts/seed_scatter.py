#!/usr/bin/env python3
"""How much a sample's void ratio scatters with its random gas: the isotropic compression of
cases/element/css_loose.toml at one preparation friction on several gas seeds, each sample's e
and Dr (by the given e limits), their mean and standard deviation; and which seed comes nearest
a target Dr (what sandquake.lab.sample_at_relative_density(seeds=N) does after its friction
search).

    .venv/bin/python scripts/seed_scatter.py [--grains 1000] [--friction 0.137] [--seeds 6] [--e-limits 0.18906,0.21740] [--target 0.4]
"""

import argparse
import pathlib
import sys

import numpy as np

import element_runs
import sandquake.lab as lab

ROOT = pathlib.Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "element" / "css_loose.toml"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grains", type=int, default=1000)
    ap.add_argument("--friction", type=float, default=0.137)
    ap.add_argument("--first-seed", type=int, default=2026, help="the case's seed")
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--e-limits", default="0.18906,0.21740")
    ap.add_argument("--target", type=float, default=0.4)
    ap.add_argument("--out", default=str(ROOT / "docs" / "element" / "seed_scatter.csv"))
    a = ap.parse_args()
    e_min, e_max = (float(x) for x in a.e_limits.split(","))
    rows = []
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        t = lab.isotropic_compression(CASE, overrides={"sample.grains": a.grains, "sample.preparation_friction": a.friction, "sample.seed": seed})
        e = t.attrs["void_ratio_prepared"]
        row = {"seed": seed, "preparation_friction": a.friction, "void_ratio": e, "relative_density": (e_max - e) / (e_max - e_min), "wall_time_s": t.attrs["wall_time_s"]}
        rows.append(row)
        element_runs.show(row)
    element_runs.write_csv(a.out, rows)
    dr = np.array([r["relative_density"] for r in rows])
    e = np.array([r["void_ratio"] for r in rows])
    best = rows[int(np.abs(dr - a.target).argmin())]
    print(f"wrote {a.out}")
    print(f"e mean {e.mean():.5f}, sd {e.std(ddof=1):.5f}; Dr mean {dr.mean():.3f}, sd {dr.std(ddof=1):.3f} over {len(rows)} seeds")
    print(f"nearest Dr {a.target}: seed {best['seed']}, Dr {best['relative_density']:.3f}")


if __name__ == "__main__":
    sys.exit(main())
