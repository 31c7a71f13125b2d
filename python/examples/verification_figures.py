"""Draws the pore-water verification figures from the CSVs tests/verification.rs writes.

    cargo test --release -p sandquake-tests --test verification
    python python/examples/verification_figures.py [--data target/verification] [--out docs/figures]

Writes `verification_seepage.png` (steady seepage through the small loose and dense grounds),
`verification_consolidation.png` (a rigid ground draining, beside Terzaghi's series) and
`verification_undrained.png` (a sealed ground and the same ground dry, shaken alike).
docs/liquefaction.md shows them.
"""

from __future__ import annotations

import argparse
import pathlib

from sandquake import plot

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT / "target" / "verification"))
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    a = ap.parse_args()
    data, out = pathlib.Path(a.data), pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    plot.seepage_profile([("loose", str(data / "seepage_small_loose_sine.csv")), ("dense", str(data / "seepage_small_dense_sine.csv"))]).savefig(out / "verification_seepage.png", dpi=110)
    plot.consolidation(str(data / "consolidation_small_loose_sine.csv"), title="small loose ground, grains still").savefig(out / "verification_consolidation.png", dpi=110)
    plot.undrained_porosity(str(data / "undrained_cyclic.csv"), title="small loose ground, 3 m/s^2 at 10 Hz").savefig(out / "verification_undrained.png", dpi=110)


if __name__ == "__main__":
    main()
