#!/usr/bin/env python3
"""The physical conductance law against Kozeny-Carman: the steady vertical seepage
(Simulation.seepage) through ground packings of several porosities and two grain sizes, with
the links by plane Poiseuille flow through the gaps ([water.conductance] model = "poiseuille",
water at 20 C), at several residual apertures a0 of touching grains.

Each packing is cases/ground/packing_small_loose.toml's box and grain distribution, dropped with
a chosen friction from a chosen starting gap (friction and gap set the porosity), at the paper's
grain size (median radius 1 mm) and at twice it (every length of the packing doubled). For each
it writes a row: the ground's 2D porosity n, the grains' specific-surface diameter
d_s = 2 sum r^2 / sum r (solid area over perimeter, times 4: the 2D form of the Sauter diameter
K-C takes), the hydraulic conductivity K = gamma_w t D of the seepage (m/s) and R^2 of its
straight profile, for each a0 (as a fraction of d_s, and the absolute 1 um of a rough quartz
surface), beside Kozeny-Carman's K = (rho_w g / mu) d^2 n^3 / (180 (1 - n)^2) at the same n and
d (lab-anchors.md).

    .venv/bin/python scripts/kozeny_carman.py [--grains 1000] [--out docs/real-sand/kozeny_carman.csv]

About 1 to 2 minutes per packing on one core (the drop), then seconds per aperture.
"""

import argparse
import pathlib
import re
import sys
import time

import numpy as np

import element_runs
import sandquake

ROOT = pathlib.Path(__file__).resolve().parents[1]
GROUND = ROOT / "cases" / "ground"
MU = 1.0e-3  # Pa s, water at 20 C (lab-anchors.md)
RHO_W, G = 1000.0, 9.81  # kg/m^3, m/s^2 (the case's)
THICKNESS = 2.0e-3  # m: the 2D slab, one median grain diameter at the paper's size

# (name, drop friction, starting gap as a fraction of the largest diameter): from the densest
# (frictionless drop with room to rearrange) to the loosest (the case's friction, rows barely
# falling), the two ground packings' recipes and three between them
PACKINGS = [
    ("f0.0", 0.0, 0.2),
    ("f0.1", 0.1, 0.2),
    ("f0.25", 0.25, 0.2),
    ("f0.5", 0.5, 0.2),
    ("f0.5-loose", 0.5, 0.005),
]
SIZES = [1.0, 2.0]  # times the paper's grains
RELATIVE_APERTURES = [0.005, 0.02, 0.05]  # a0 / d_s
ROUGHNESS = 1.0e-6  # m: a rough quartz surface's asperities, of order a micrometre


def set_key(text, key, value):
    """`text` with `key = ...` (first occurrence at the start of a line) set to `value`."""
    new, n = re.subn(rf"(?m)^{re.escape(key)}\s*=\s*[^#\n]*", f"{key} = {value} ", text, count=1)
    if n != 1:
        sys.exit(f"kozeny_carman.py: no `{key}` to set")
    return new


def packing_file(work, name, friction, gap, size, grains):
    text = (GROUND / "packing_small_loose.toml").read_text()
    for key, value in [
        ("name", f'"kc_{name}_x{size:g}"'),
        ("particles", grains),
        ("radius_median", 1.0e-3 * size),
        ("radius_min", 0.8e-3 * size),
        ("radius_max", 1.25e-3 * size),
        ("initial_gap", gap),
        ("radius", 1.0e-3 * size),
        ("wall_spacing", 2.2e-3 * size),
        ("friction", friction),
    ]:
        text = set_key(text, key, value)
    path = work / f"packing_{name}_x{size:g}.toml"
    path.write_text(text)
    return path


def case_file(work, packing, size, a0):
    text = (GROUND / "small_loose_sine.toml").read_text()
    text = set_key(text, "file", f'"{packing.name}"')
    text = "\n".join(line for line in text.splitlines() if not line.startswith("permeability_"))
    text += f"""

[water.conductance]
model = "poiseuille"
viscosity = {MU}
thickness = {THICKNESS * size}
residual_aperture = {a0}
"""
    path = work / f"case_{packing.stem}_a{a0:.3e}.toml"
    path.write_text(text)
    return path


def kozeny_carman(n, d):
    """K (m/s) of Kozeny-Carman at porosity n and diameter d (m)."""
    return RHO_W * G / MU * d * d * n**3 / (180.0 * (1.0 - n) ** 2)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grains", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=str(ROOT / "docs" / "real-sand" / "kozeny_carman.csv"))
    a = ap.parse_args()
    work = ROOT / "target" / "kozeny_carman"
    work.mkdir(parents=True, exist_ok=True)
    rows = []
    for size in SIZES:
        for name, friction, gap in PACKINGS:
            packing = packing_file(work, name, friction, gap, size, a.grains)
            apertures = [("roughness", ROUGHNESS)] + [(f"{f:g} d_s", None) for f in RELATIVE_APERTURES]
            d_s = None
            for label, a0 in apertures:
                t0 = time.time()
                if a0 is None:
                    a0 = float(label.split()[0]) * d_s
                sim = sandquake.Simulation.from_case(case_file(work, packing, size, a0), threads=a.threads)
                free = sim.roles == 0
                r = sim.radii[free]
                d_s = 2.0 * float(np.sum(r * r) / np.sum(r))
                n = sim.sample()["porosity"]
                s = sim.seepage(1.0)
                k_kc = kozeny_carman(n, d_s)
                row = {
                    "packing": name,
                    "size": size,
                    "drop_friction": friction,
                    "starting_gap": gap,
                    "porosity": n,
                    "d_s_m": d_s,
                    "aperture": label,
                    "a0_m": a0,
                    "K_m_per_s": s["hydraulic_conductivity"],
                    "R2": s["linearity"],
                    "K_kozeny_carman_m_per_s": k_kc,
                    "K_over_kozeny_carman": s["hydraulic_conductivity"] / k_kc,
                    "wall_time_s": time.time() - t0,
                }
                rows.append(row)
                print(
                    f"{name:>11} x{size:g}: n {n:.4f}, d_s {d_s * 1e3:.3f} mm, a0 {label:>10} ({a0:.2e} m): K {row['K_m_per_s']:.3e} m/s (R^2 {s['linearity']:.4f}), K-C {k_kc:.3e}, ratio {row['K_over_kozeny_carman']:.3e}  [{row['wall_time_s']:.0f} s]",
                    flush=True,
                )
    element_runs.write_csv(a.out, rows)
    print(f"wrote {a.out}")
    # the d^2 scaling: the same recipe at twice the size, per aperture
    print("\nK(2x) / K(1x) by packing and aperture (d^2 scaling: 4 at a0 in proportion to d; K-C's own ratio beside)")
    for name, _, _ in PACKINGS:
        for label in ["roughness"] + [f"{f:g} d_s" for f in RELATIVE_APERTURES]:
            one = [r for r in rows if r["packing"] == name and r["aperture"] == label and r["size"] == 1.0]
            two = [r for r in rows if r["packing"] == name and r["aperture"] == label and r["size"] == 2.0]
            if one and two:
                print(f"  {name:>11} {label:>10}: {two[0]['K_m_per_s'] / one[0]['K_m_per_s']:.3f}  (K-C {two[0]['K_kozeny_carman_m_per_s'] / one[0]['K_kozeny_carman_m_per_s']:.3f})")


if __name__ == "__main__":
    main()
