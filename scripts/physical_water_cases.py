#!/usr/bin/env python3
"""Case 3 (drained) and case 1 (undrained) of the paper with physical water: does the drained
case drain, and the undrained one stay undrained, at the paper's geometry?

Each variant is the paper's case file with its water replaced (written to a scratch copy: the
paper's permeabilities must go when [water.conductance] comes):
- "paper": the case as shipped (Table 2's E_w 2.4e3 N/m, Table 3's permeabilities);
- "poiseuille a0=X": the links by plane Poiseuille flow through the gaps (water's viscosity,
  1.0e-3 Pa s; t = 2 mm, one grain diameter) with residual aperture X m, E_w as the paper's;
- "real water, poiseuille a0=X": the same with E_w = 2.2e9 Pa x 2 mm = 4.4e6 N/m (dt from the
  water's stiffness, "auto").
All with physical water run the implicit pore solver (the explicit one is unstable there).

For each run it prints drainage_scan.py's measures: the largest block pressure (N/m), how much
blocks 1-4 breathe against the dry case 2, the grains' relative speed against dry, the wall
time; and the implicit solver's CG iterations per solve.

    .venv/bin/python scripts/physical_water_cases.py [--apertures 1e-6 5e-5] [--until 0.2] [--out docs/real-sand/physical_water_cases.csv]
"""

import argparse
import pathlib
import re
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAPER = ROOT / "cases" / "paper"
sys.path.insert(0, str(ROOT / "python" / "examples"))
from drainage_scan import measure, measure_file  # noqa: E402

import element_runs  # noqa: E402
import sandquake  # noqa: E402

REAL_EW = 4.4e6  # N/m: water's 2.2e9 Pa over the 2 mm slab
THICKNESS = 2.0e-3  # m
MU = 1.0e-3  # Pa s


def physical(name, tmp, a0, bulk_modulus):
    """Paper case `name` with the Poiseuille law (residual aperture a0, m), E_w `bulk_modulus`
    (N/m) and the implicit solver, written into `tmp`."""
    text = (PAPER / f"{name}.toml").read_text()
    text = re.sub(r'(?m)^file = "packing.toml"', f'file = "{PAPER / "packing.toml"}"', text)
    text = "\n".join(line for line in text.splitlines() if not line.startswith("permeability_"))
    text = re.sub(r"(?m)^bulk_modulus = [^#\n]*", f"bulk_modulus = {bulk_modulus:e} ", text)
    text = re.sub(r'(?m)^pore_solver = [^#\n]*', 'pore_solver = "implicit" ', text)
    if bulk_modulus > 1e5:
        text = re.sub(r"(?m)^dt = [^#\n]*", 'dt = "auto" ', text)
        text = re.sub(r"(?m)^dt_reason = [^\n]*\n", "", text)
    text += f"""
[water.conductance]
model = "poiseuille"
viscosity = {MU}
thickness = {THICKNESS}
residual_aperture = {a0}
frame_flow = {"true" if name == "case3" else "false"}
"""
    path = tmp / f"{name}_a{a0:.1e}_ew{bulk_modulus:.1e}.toml"
    path.write_text(text)
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--apertures", type=float, nargs="+", default=[1e-6, 5e-5])
    ap.add_argument("--until", type=float, default=None)
    ap.add_argument("--real-water-only", action="store_true", help="leave out the paper's E_w with the Poiseuille law")
    ap.add_argument("--out", default=str(ROOT / "docs" / "real-sand" / "physical_water_cases.csv"))
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        snap = {"output.snapshot_interval": 0.001}
        dry = measure(PAPER / "case2.toml", snap, tmp / "dry.h5", a.until)
        runs = [("case1", "paper", PAPER / "case1.toml"), ("case3", "paper", PAPER / "case3.toml")]
        for a0 in a.apertures:
            for ew, label in ([] if a.real_water_only else [(2.4e3, "poiseuille")]) + [(REAL_EW, "real water, poiseuille")]:
                for name in ("case1", "case3"):
                    runs.append((name, f"{label} a0={a0:g}", physical(name, tmp, a0, ew)))
        for name, label, case in runs:
            h5 = tmp / "run.h5"
            start = time.perf_counter()
            sandquake.run_case(case, h5, until=a.until, overrides=snap)
            m = {**measure_file(h5), "wall": time.perf_counter() - start}
            h5.unlink()
            steps, iterations = m["attrs"].get("steps", 0), m["attrs"].get("pore_solver_iterations", 0)
            rel = m["swing"][:4] / dry["swing"][:4]
            row = {
                "case": name,
                "water": label,
                "largest_block_pressure_N_per_m": m["largest"],
                "swing_over_dry_min": rel.min(),
                "swing_over_dry_max": rel.max(),
                "contact_speed_over_dry": m["speed"] / dry["speed"],
                "cg_iterations_per_solve": iterations / steps if steps else 0.0,
                "wall_s": m["wall"],
            }
            rows.append(row)
            print(
                f"| {name} | {label} | {m['largest']:.3f} | {rel.min():.2f}-{rel.max():.2f} | {m['speed'] / dry['speed']:.2f} | {row['cg_iterations_per_solve']:.0f} | {m['wall']:.0f} |",
                flush=True,
            )
    element_runs.write_csv(a.out, rows)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
