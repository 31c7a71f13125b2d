#!/usr/bin/env python3
"""The element tests' figures from the tables the study scripts write: the biaxial tests'
mobilised friction angle and volumetric strain against axial strain, and their paths in
e - log p (docs/element/biaxial_series.csv, from scripts/biaxial_study.py); the undrained
routes' effective stress paths and r_u (docs/element/undrained_paths.csv, from
scripts/undrained_routes.py).

    .venv/bin/python scripts/element_figures.py
"""

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

ROOT = pathlib.Path(__file__).resolve().parents[1]


def save(fig, ax, legend, fontsize, name):
    """Grids every panel, puts the legend on panel `legend`, writes docs/figures/`name`."""
    for a in ax:
        a.grid(alpha=0.3)
    ax[legend].legend(fontsize=fontsize)
    fig.tight_layout()
    out = ROOT / "docs" / "figures" / name
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


def undrained_paths():
    s = pd.read_csv(ROOT / "docs" / "element" / "undrained_paths.csv")
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for route, g in s.groupby("route", sort=False):
        style = "-" if route == "constant volume" else ("--" if route.startswith("sealed") else ":")
        ax[0].plot(g["sigma_v_eff"], g["tau"], style, lw=0.8, label=route)
        ax[1].plot(g["time"] - g["time"].iloc[0], g["r_u"], style, lw=0.8, label=route)
    ax[0].set(xlabel="sigma'_v (N/m)", ylabel="tau (N/m)", title="effective stress paths")
    ax[1].set(xlabel="time in the test (s)", ylabel="r_u = 1 - sigma'_v / sigma'_v0", title="r_u")
    save(fig, ax, 1, 7, "element_undrained_routes.png")


def main():
    if (ROOT / "docs" / "element" / "undrained_paths.csv").exists():
        undrained_paths()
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
    save(fig, ax, 0, 8, "element_biaxial.png")


if __name__ == "__main__":
    sys.exit(main())
