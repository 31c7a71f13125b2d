#!/usr/bin/env python3
"""The r_u generation curve of a cyclic simple shear against Seed et al.'s (1975):
r_u = 1/2 + (1/pi) arcsin(2 (N / N_L)^(1/alpha) - 1), alpha about 0.7 in the lab
(../shared/data/lab-anchors.md). r_u is read where the shear stress crosses zero (the
residual pressure, as the lab reads it), N from the count of those crossings (two per cycle, the
first at a half cycle), N_L the run's cycles_to_ru; alpha is fitted by least squares over
0 < N / N_L < 1.

    .venv/bin/python scripts/ru_generation.py OUTPUT.h5
"""

import math
import sys

import numpy as np

import sandquake.lab as lab


def seed(x, alpha):
    return 0.5 + np.arcsin(np.clip(2.0 * x ** (1.0 / alpha) - 1.0, -1.0, 1.0)) / math.pi


def main():
    t = lab.read(sys.argv[1])
    n_l = t.attrs["cycles_to_ru"]
    if not math.isfinite(n_l):
        raise SystemExit("the test did not reach r_u 0.95: no N_L")
    tau, ru = t["tau"].to_numpy(), t["r_u"].to_numpy()
    # the zero crossings of tau after the first quarter cycle: N = 0.5, 1.0, 1.5, ...
    crossings = np.nonzero(np.sign(tau[1:]) != np.sign(tau[:-1]))[0] + 1
    n = 0.5 * np.arange(1, len(crossings) + 1)
    r = ru[crossings]
    keep = n / n_l < 1.0
    x, y = n[keep] / n_l, r[keep]
    if len(x) < 3:
        raise SystemExit(f"only {len(x)} zero crossings before N_L = {n_l}")
    # alpha on a fine grid over [0.1, 5] (the misfit is smooth and one-dimensional)
    grid = np.linspace(0.1, 5.0, 4901)
    misfit = np.array([((seed(x, a) - y) ** 2).sum() for a in grid])
    alpha = grid[misfit.argmin()]
    print(f"N_L = {n_l:.2f} cycles; {len(x)} residual r_u readings before it; fitted alpha = {alpha:.2f} (rms {math.sqrt(misfit.min() / len(x)):.3f}); the lab's about 0.7")
    print("| N / N_L | r_u (tau = 0) | Seed, alpha 0.7 | Seed, fitted |")
    print("|---|---|---|---|")
    for xi, yi in zip(x, y):
        print(f"| {xi:.2f} | {yi:.3f} | {seed(xi, 0.7):.3f} | {seed(xi, alpha):.3f} |")


if __name__ == "__main__":
    sys.exit(main())
