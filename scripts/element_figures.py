#!/usr/bin/env python3
"""The element tests' figures from the tables the study scripts write: the biaxial tests'
mobilised friction angle and volumetric strain against axial strain, and their paths in
e - log p (docs/element/biaxial_series.csv, from scripts/biaxial_study.py).

    .venv/bin/python scripts/element_figures.py
"""

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    s = pd.read_csv(ROOT / "docs" / "element" / "biaxial_series.csv")
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    for (kind, p0), g in s.groupby(["sample", "p0"]):
        style = "-" if kind == "dense" else "--"
        label = f"{kind}, p0 = {p0} N/m"
        ax[0].plot(100 * g["eps_a"], g["phi"].rolling(25, center=True, min_periods=1).mean(), style, label=label)
        ax[1].plot(100 * g["eps_a"], 100 * g["eps_v"], style, label=label)
        ax[2].semilogx(g["p"].rolling(25, center=True, min_periods=1).mean(), g["void_ratio"], style, label=label)
    ax[0].set(xlabel="axial strain (%)", ylabel="mobilised friction angle (deg, running mean)", title="drained biaxial: stress ratio")
    ax[1].set(xlabel="axial strain (%)", ylabel="volumetric strain (%, compression +)", title="volumetric strain")
    ax[2].set(xlabel="mean stress p (N/m, running mean)", ylabel="void ratio e", title="paths in e - log p")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    out = ROOT / "docs" / "figures" / "element_biaxial.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
