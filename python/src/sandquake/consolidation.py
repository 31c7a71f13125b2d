"""Terzaghi's one-dimensional consolidation for a ground that drains through its surface only,
from any initial excess-pressure profile (docs/real-sand.md, "Reconsolidation"): what a
shaken ground's dissipation at rest is compared with.

    du/dt = c_v d2u/dzeta2,   u(0, t) = 0 (the drained surface),   du/dzeta(H, t) = 0 (the floor)

with zeta the depth below the surface. For an initial profile u0(zeta) the solution is the
series u = sum_m A_m sin(M zeta / H) exp(-M^2 c_v t / H^2), M = pi (2m + 1) / 2,
A_m = (2 / H) int_0^H u0 sin(M zeta / H) dzeta. The layers of an output file are bands of
depth, so the initial profile is taken constant over each band and the solution is averaged
over each band, both exactly.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["terzaghi_layers", "settlement"]


def _band_integrals(edges: np.ndarray, depth: float, m: np.ndarray) -> np.ndarray:
    """int over each band of sin(M zeta / H) dzeta: (bands, terms)."""
    c = np.cos(m[None, :] * edges[:, None] / depth)
    return (depth / m[None, :]) * (c[:-1] - c[1:])


def terzaghi_layers(initial: Sequence[float], edges: Sequence[float], cv: float, times: Sequence[float], terms: int = 2000) -> np.ndarray:
    """The band means of the excess pressure at each of `times` (s after the start), for the
    band means `initial` (any unit) between depths `edges` (m below the drained surface,
    increasing, the last the impermeable floor), with the consolidation coefficient `cv`
    (m^2/s): an array (times, bands)."""
    u0 = np.asarray(initial, dtype=float)
    z = np.asarray(edges, dtype=float)
    if z.ndim != 1 or z.size != u0.size + 1 or np.any(np.diff(z) <= 0) or z[0] != 0.0:
        raise ValueError("edges: one more than the bands, increasing from the surface at 0 (m)")
    depth = z[-1]
    m = np.pi * (2 * np.arange(terms) + 1) / 2.0
    band = _band_integrals(z, depth, m)
    coefficients = (2.0 / depth) * (u0[:, None] * band).sum(axis=0)
    t = np.asarray(times, dtype=float)
    decay = np.exp(-np.outer(t, m**2) * cv / depth**2)
    return (decay * coefficients[None, :]) @ band.T / np.diff(z)[None, :]


def settlement(initial: Sequence[float], edges: Sequence[float], cv: float, mv: float, times: Sequence[float], terms: int = 2000) -> np.ndarray:
    """The surface's settlement (m) at `times`, for a skeleton of compressibility `mv` (the
    volumetric strain per unit effective-stress gain, 1 / the pressure's unit): each band's
    strain is mv times the pressure it has lost."""
    u = terzaghi_layers(initial, edges, cv, times, terms)
    thickness = np.diff(np.asarray(edges, dtype=float))
    return mv * ((np.asarray(initial, dtype=float)[None, :] - u) * thickness[None, :]).sum(axis=1)
