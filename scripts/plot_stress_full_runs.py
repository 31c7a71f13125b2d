"""Figure of the stress cases' full runs (docs/accuracy.md, "Stress cases: full runs").

    python scripts/plot_stress_full_runs.py [RUN_DIR] [OUT_PNG]

RUN_DIR holds the outputs of `scripts/stress_full_runs.sh` (default /tmp/sandquake-stress);
needs the Python package (`pip install ./python`).
"""

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sandquake import results

runs = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/sandquake-stress")
out = pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else pathlib.Path(__file__).resolve().parents[1] / "docs" / "accuracy" / "stress_full_runs.png")
fig, (left, right) = plt.subplots(1, 2, figsize=(13, 4.2))
for i, h5 in enumerate(sorted(runs.glob("*.h5"))):
    r = results.open_result(str(h5), snapshots=False)
    style = "-" if i % 2 == 0 else "--"
    left.plot(r.time, r.series["porosity"] - r.series["porosity"][0], style, lw=1, label=h5.stem)
    if r.saturated:
        right.plot(r.time, r.series["block_excess_pore_pressure"][:, :4].mean(axis=1), style, lw=1, label=h5.stem)
left.set(xlabel="t (s)", ylabel="porosity change", title="stress cases: porosity (full runs)")
right.set(xlabel="t (s)", ylabel="mean excess pressure, blocks 1-4 (N/m)", title="saturated stress cases", ylim=(-1.5, 1.5))
for ax in (left, right):
    ax.legend(fontsize=6, ncol=2)
fig.tight_layout()
fig.savefig(out, dpi=100)
print(f"wrote {out}")
