#!/usr/bin/env python3
"""Resistance curves of the model sand: undrained cyclic simple shear by constant volume
(cases/element/css_loose.toml) on samples compressed with several preparation frictions, at a
falling series of CSRs, each to liquefaction or 30 cycles (a sample stops at its first CSR
that does not liquefy it: the lower ones would not either).

For each sample: its void ratio and relative density Dr = (e_max - e) / (e_max - e_min), with
e_min the frictionless preparation's and e_max the preparation at friction 1.0 (twice the test's
0.5) at the same p0; per CSR the cycles to r_u >= 0.95 and to 3 % single-amplitude shear strain;
the fit CSR = a N^-b over the liquefied tests (N to 3 % strain) with b's 95 % interval; CRR at 15
cycles. Each sample is made once (the run's sample cache) and reused for its CSRs.

    .venv/bin/python scripts/resistance_curves.py [--grains 1000] [--drs 0.4,0.6,0.8] [--out docs/element/resistance.csv] [--set KEY=VALUE ...]
"""

import argparse
import csv
import math
import pathlib
import sys
import tempfile

import numpy as np

import element_runs
import sandquake.lab as lab
from sandquake._toml import read_value

ROOT = pathlib.Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "element" / "css_loose.toml"


def run(binary, grains, mu, csr, max_cycles, out, extra=None, seed=None):
    sets = {**(extra or {}), "sample.grains": grains, "sample.preparation_friction": mu, "test.csr": csr, "test.max_cycles": float(max_cycles)}
    if seed is not None:
        sets["sample.seed"] = seed
    return element_runs.run(binary, CASE, sets, out).attrs


def fit(rows, key="cycles_to_strain"):
    """log CSR = log a - b log N over rows with a finite N (the cycles to the criterion `key`);
    returns (a, b, b_lo, b_hi, n)."""
    pts = [(r[key], r["csr"]) for r in rows if math.isfinite(r[key]) and r[key] >= 0.5]
    if len(pts) < 3:
        return None
    x = np.log([p[0] for p in pts])
    y = np.log([p[1] for p in pts])
    n = len(x)
    slope, intercept = np.polyfit(x, y, 1)
    resid = y - (slope * x + intercept)
    s2 = resid @ resid / (n - 2)
    se = math.sqrt(s2 / ((x - x.mean()) @ (x - x.mean())))
    try:
        from scipy.stats import t

        q = t.ppf(0.975, n - 2)
    except ImportError:  # pragma: no cover
        q = 2.0
    b = -slope
    return math.exp(intercept), b, b - q * se, b + q * se, n


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=str(ROOT / "target" / "release" / "sandquake"))
    ap.add_argument("--grains", type=int, default=1000)
    ap.add_argument("--frictions", default="0.0,0.1,0.3,1.0", help="preparation frictions, comma separated")
    ap.add_argument("--drs", default=None, help="target relative densities (fractions, comma separated): each sample's preparation friction is found by sandquake.lab.sample_at_relative_density within --dr-tolerance, in place of --frictions")
    ap.add_argument("--dr-tolerance", type=float, default=0.02)
    ap.add_argument("--seeds", type=int, default=0, help="with --drs: gases tried again at the nearest friction when the search misses the tolerance (sandquake.lab.sample_at_relative_density's seeds)")
    ap.add_argument("--e-limits", default=None, help="e_min,e_max measured before (by sandquake.lab.void_ratio_limits at the same grains), in place of measuring them again")
    ap.add_argument("--csrs", default="0.33,0.22,0.15,0.1,0.07,0.045,0.03,0.02", help="CSRs tried in this order (from the highest down)")
    ap.add_argument("--max-cycles", type=float, default=30.0)
    ap.add_argument("--out", default=str(ROOT / "docs" / "element" / "resistance.csv"))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a case setting for the samples, the e limits and the tests alike (repeatable), e.g. contact.rolling.friction=0.1")
    a = ap.parse_args()
    extra = {k: read_value(v) for k, v in (kv.split("=", 1) for kv in a.set)}
    rows = []
    samples = [(float(m), None) for m in a.frictions.split(",")]
    limits = tuple(float(x) for x in a.e_limits.split(",")) if a.e_limits else None
    if a.drs:
        small = {**extra, "sample.grains": a.grains}
        limits = tuple(float(x) for x in a.e_limits.split(",")) if a.e_limits else lab.void_ratio_limits(CASE, overrides=small)
        print(f"e_min {limits[0]:.5f}, e_max {limits[1]:.5f}", flush=True)
        samples = []
        for dr in [float(x) for x in a.drs.split(",")]:
            t = lab.sample_at_relative_density(CASE, dr, *limits, tolerance=a.dr_tolerance, seeds=a.seeds, overrides=small)
            print(f"Dr {dr}: trials\n{t.to_string()}\nchosen friction {t.attrs['preparation_friction']}, seed {t.attrs['seed']} (Dr {t.attrs['relative_density']:.3f}, reached {t.attrs['reached']})", flush=True)
            samples.append((t.attrs["preparation_friction"], t.attrs["seed"]))
    with tempfile.TemporaryDirectory() as d:
        for mu, seed in samples:
            for csr in [float(c) for c in a.csrs.split(",")]:
                r = run(a.binary, a.grains, mu, csr, a.max_cycles, pathlib.Path(d) / "t.h5", extra, seed)
                row = {
                    "preparation_friction": mu,
                    "seed": seed if seed is not None else "case",
                    "csr": csr,
                    "void_ratio": r["void_ratio_prepared"],
                    "sigma_v0": r["sigma_v0"],
                    "cycles_to_ru": r["cycles_to_ru"],
                    "cycles_to_strain": r["cycles_to_strain"],
                    "cycles": r["cycles"],
                    "max_inertial_number": r["max_inertial_number"],
                    "wall_time_s": r["wall_time_s"],
                }
                rows.append(row)
                print(", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()), flush=True)
                if not (math.isfinite(row["cycles_to_strain"]) or math.isfinite(row["cycles_to_ru"])):
                    break
    e = {(r["preparation_friction"], r["seed"]): r["void_ratio"] for r in rows}
    e_min, e_max = limits if limits else (e.get((0.0, "case")), e.get((1.0, "case")))
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()) + ["relative_density"])
        w.writeheader()
        for r in rows:
            dr = (e_max - r["void_ratio"]) / (e_max - e_min) if e_min is not None and e_max is not None and e_max > e_min else float("nan")
            w.writerow({**r, "relative_density": dr})
    print(f"\nwrote {out}")
    print(f"e_min {e_min}, e_max {e_max}")
    print("| preparation friction, seed | e | Dr | criterion | a | b (95 % interval) | CRR15 | tests fitted |")
    print("|---|---|---|---|---|---|---|---|")
    for mu in sorted(e, key=str):
        rs = [r for r in rows if (r["preparation_friction"], r["seed"]) == mu]
        dr = (e_max - e[mu]) / (e_max - e_min) if e_min is not None and e_max is not None and e_max > e_min else float("nan")
        for key, name in [("cycles_to_ru", "r_u 0.95"), ("cycles_to_strain", "3 % strain")]:
            fitted = fit(rs, key)
            if fitted:
                aa, b, lo, hi, n = fitted
                print(f"| {mu[0]}, {mu[1]} | {e[mu]:.4f} | {dr:.2f} | {name} | {aa:.3f} | {b:.2f} ({lo:.2f} to {hi:.2f}) | {aa * 15 ** -b:.3f} | {n} |")
            else:
                print(f"| {mu[0]}, {mu[1]} | {e[mu]:.4f} | {dr:.2f} | {name} | - | fewer than 3 tests reached it in at least half a cycle | - | - |")


if __name__ == "__main__":
    sys.exit(main())
