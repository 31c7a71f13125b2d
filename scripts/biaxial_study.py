#!/usr/bin/env python3
"""The model sand's friction angles and critical-state line: drained biaxial compression
(cases/element/biaxial_loose.toml, biaxial_dense.toml) of loose and dense samples at several
confining stresses, each to 20 % axial strain.

Per test: the peak mobilised friction angle (sin phi = (s1 - s3) / (s1 + s3), running mean over
1 % of axial strain) and where it is, the mean over 15-20 % (the critical state, if the volume
has stopped changing: d eps_v / d eps_a is printed), the void ratio and mean stress there, the
largest dilatancy angle, and how well the servo held the lateral stress. Then the critical-state
line e_c = Gamma - lambda log10 p_c through the end states of every test.

    .venv/bin/python scripts/biaxial_study.py [--binary B] [--grains 1000] [--stresses 0.6,2.4]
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
    ap.add_argument("--stresses", default="0.6,2.4", help="confining stresses p0, N/m, comma separated")
    ap.add_argument("--kinds", default="loose,dense")
    ap.add_argument("--out", default=str(ROOT / "docs" / "element" / "biaxial.csv"))
    ap.add_argument("--series", default=str(ROOT / "docs" / "element" / "biaxial_series.csv"), help="every test's series (for the figures)")
    a = ap.parse_args()
    rows, series = [], []
    with tempfile.TemporaryDirectory() as d:
        for kind in a.kinds.split(","):
            for p0 in [float(s) for s in a.stresses.split(",")]:
                case = ROOT / "cases" / "element" / f"biaxial_{kind}.toml"
                t = run(a.binary, case, {"sample.grains": a.grains, "sample.stress": p0}, pathlib.Path(d) / "b.h5")
                at = t.attrs
                row = {"sample": kind, "p0": p0, "e0": at["void_ratio_prepared"]}
                for k in ["peak_friction_angle", "peak_strain", "critical_friction_angle", "critical_void_ratio", "critical_mean_stress", "critical_dilatancy", "max_dilatancy_angle", "lateral_error_mean", "lateral_error_mean_abs", "max_inertial_number", "wall_time_s"]:
                    row[k] = at[k]
                rows.append(row)
                show(row)
                step = max(1, len(t) // 400)
                for _, s in t.iloc[::step].iterrows():
                    series.append({"sample": kind, "p0": p0, "eps_a": s["eps_a"], "eps_v": s["eps_v"], "phi": s["phi"], "p": s["p"], "void_ratio": s["void_ratio"]})
    write_csv(a.out, rows)
    write_csv(a.series, series)
    print(f"\nwrote {a.out} and {a.series}")
    print("| sample | p0 (N/m) | e0 | peak phi (deg) at eps_a | phi at 15-20 % (deg) | d eps_v / d eps_a there | e there | p there (N/m) | largest psi (deg) | servo bias, mean deviation |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['sample']} | {r['p0']} | {r['e0']:.4f} | {r['peak_friction_angle']:.1f} at {100 * r['peak_strain']:.1f} % | {r['critical_friction_angle']:.1f} | {r['critical_dilatancy']:+.3f} | {r['critical_void_ratio']:.4f} | {r['critical_mean_stress']:.3f} | {r['max_dilatancy_angle']:.1f} | {100 * r['lateral_error_mean']:+.2f} %, {100 * r['lateral_error_mean_abs']:.1f} % |"
        )
    if len(rows) >= 2:
        x = np.log10([r["critical_mean_stress"] for r in rows])
        y = np.array([r["critical_void_ratio"] for r in rows])
        slope, gamma = np.polyfit(x, y, 1)
        print(f"\ncritical-state line through the end states: e_c = {gamma:.4f} - {-slope:.4f} log10(p_c / (1 N/m)) ({len(rows)} tests)")


if __name__ == "__main__":
    sys.exit(main())
