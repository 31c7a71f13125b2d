#!/usr/bin/env python3
"""The routes to an undrained cyclic simple shear, side by side: constant volume
(cases/element/css_loose.toml), water sealed in the void at one pressure
(cases/element/css_sealed.toml) and the pore network sealed in the cell
(cases/element/css_network.toml), the water's modulus from real water down to softer ones, on one
sample and one CSR.

All start from the same cached sample. Per route: the cycles to r_u >= 0.95 and to 3 % shear
strain, the volumetric strain the water allowed, Skempton's B estimated from the first loading
(the water's share of the total vertical stress's change would be B for an isotropic load; here
the drop of the grains' stress is all taken by the water as the total is held), and the largest
difference of r_u = 1 - sigma'_v / sigma'_v0 from the constant-volume test's at the same time
before either liquefies.

The effective stress paths (sigma'_v, tau, u, r_u against time, every 5th sample) go to
--paths.

    .venv/bin/python scripts/undrained_routes.py [--binary B] [--grains 1000] [--friction 0.1] [--csr 0.15] [--routes sealed,network]
"""

import argparse
import pathlib
import sys
import tempfile

import numpy as np

from element_runs import run, show, write_csv

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=str(ROOT / "target" / "release" / "sandquake"))
    ap.add_argument("--grains", type=int, default=1000)
    ap.add_argument("--friction", type=float, default=0.1, help="preparation friction of the sample")
    ap.add_argument("--csr", type=float, default=0.15)
    ap.add_argument("--max-cycles", type=float, default=20.0)
    ap.add_argument("--moduli", default="2.2e9,2.2e7,2.2e6", help="water bulk moduli, Pa (over the case's 2 mm thickness)")
    ap.add_argument("--routes", default="sealed,network", help="which water routes beside constant volume: sealed (one pressure), network (the pores)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "element" / "undrained_routes.csv"))
    ap.add_argument("--paths", default=str(ROOT / "docs" / "element" / "undrained_paths.csv"))
    a = ap.parse_args()
    common = {"sample.grains": a.grains, "sample.preparation_friction": a.friction, "test.csr": a.csr, "test.max_cycles": a.max_cycles}
    rows, series = [], {}
    with tempfile.TemporaryDirectory() as d:
        cv = run(a.binary, ROOT / "cases" / "element" / "css_loose.toml", common, pathlib.Path(d) / "cv.h5")
        series["constant volume"] = cv
        cases = {"sealed": "css_sealed.toml", "network": "css_network.toml"}
        for route in a.routes.split(","):
            for m in [float(x) for x in a.moduli.split(",")]:
                name = f"{route}, K_w {m:.1e} Pa"
                series[name] = run(a.binary, ROOT / "cases" / "element" / cases[route], {**common, "test.undrained.bulk_modulus": m}, pathlib.Path(d) / "s.h5")
                print(f"{name}: {series[name].attrs['wall_time_s']:.0f} s", flush=True)
    t_cv = cv["time"].to_numpy()
    for name, t in series.items():
        at = t.attrs
        # before either liquefies: the first time r_u reaches 0.95 in either
        def first(table):
            hit = np.nonzero(table["r_u"].to_numpy() >= 0.95)[0]
            return table["time"].iloc[hit[0]] if len(hit) else table["time"].iloc[-1]

        end = min(first(t), first(cv))
        times = t_cv[t_cv <= end]
        diff = np.abs(np.interp(times, t["time"], t["r_u"]) - np.interp(times, cv["time"], cv["r_u"])).max() if len(times) else float("nan")
        ev = 1.0 - t["area"].to_numpy() / t["area"].iloc[0]
        row = {
            "route": name,
            "void_ratio": at["void_ratio_prepared"],
            "sigma_v0": at["sigma_v0"],
            "water_modulus_2d": at.get("water_modulus", float("nan")),
            "cycles_to_ru": at["cycles_to_ru"],
            "cycles_to_strain": at["cycles_to_strain"],
            "largest_volumetric_strain": float(np.abs(ev).max()),
            "largest_ru_difference_before_liquefaction": float(diff),
            "dt": at["dt"],
            "wall_time_s": at["wall_time_s"],
        }
        rows.append(row)
        show(row)
    write_csv(a.out, rows)
    paths = []
    for name, t in series.items():
        u = t["u"].to_numpy() if "u" in t else np.zeros(len(t))
        for k in range(0, len(t), 5):
            paths.append({"route": name, "time": t["time"].iloc[k], "sigma_v_eff": t["syy"].iloc[k], "tau": t["tau"].iloc[k], "u": u[k], "r_u": t["r_u"].iloc[k]})
    write_csv(a.paths, paths)
    print(f"\nwrote {a.out}")
    print("| route | K_w t (N/m) | cycles to r_u 0.95 | cycles to 3 % | largest volumetric strain | largest r_u difference before liquefaction |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['route']} | {r['water_modulus_2d']:.2e} | {r['cycles_to_ru']:.2f} | {r['cycles_to_strain']:.2f} | {r['largest_volumetric_strain']:.2e} | {r['largest_ru_difference_before_liquefaction']:.3f} |")


if __name__ == "__main__":
    sys.exit(main())
