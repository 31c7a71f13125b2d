#!/usr/bin/env python3
"""Whether a cyclic simple shear's result has converged in its half period: the same sample and
CSR (cases/element/css_loose.toml) with test.half_period halved and doubled. A half cycle lasts
at least half_period while the sample is stiff (docs/element-tests.md); if the cycles to
liquefaction change with it, the loading is too fast for the grains to relax.

    .venv/bin/python scripts/half_period_check.py [--binary B] [--grains 1000] [--friction 0.1] [--csr 0.15] [--half-periods 0.01,0.02,0.04]
"""

import argparse
import pathlib
import sys
import tempfile

from element_runs import run

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=str(ROOT / "target" / "release" / "sandquake"))
    ap.add_argument("--grains", type=int, default=1000)
    ap.add_argument("--friction", type=float, default=0.1)
    ap.add_argument("--csr", type=float, default=0.15)
    ap.add_argument("--max-cycles", type=float, default=20.0)
    ap.add_argument("--half-periods", default="0.01,0.02,0.04")
    a = ap.parse_args()
    print("| half_period (s) | cycles to r_u 0.95 | cycles to 3 % | fewest steps per half cycle | largest I | wall (s) |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        for hp in [float(x) for x in a.half_periods.split(",")]:
            sets = {"sample.grains": a.grains, "sample.preparation_friction": a.friction, "test.csr": a.csr, "test.max_cycles": a.max_cycles, "test.half_period": hp}
            at = run(a.binary, ROOT / "cases" / "element" / "css_loose.toml", sets, pathlib.Path(d) / "h.h5").attrs
            print(f"| {hp} | {at['cycles_to_ru']:.2f} | {at['cycles_to_strain']:.2f} | {at['fewest_steps_per_half_cycle']} | {at['max_inertial_number']:.2e} | {at['wall_time_s']:.0f} |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
