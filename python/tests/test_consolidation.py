"""Terzaghi's series for a layered initial profile (sandquake.consolidation) against an
independent brute-force solve: an implicit finite-difference diffusion on a fine grid."""

import numpy as np
import pytest

from sandquake.consolidation import settlement, terzaghi_layers


def finite_difference(initial, edges, cv, times, cells=3000):
    """Backward Euler in time and second differences in depth on `cells` cells, drained at the
    surface (u = 0 a half cell above the first), sealed at the floor; band means of the cells."""
    edges = np.asarray(edges, float)
    h = edges[-1] / cells
    centre = (np.arange(cells) + 0.5) * h
    band = np.searchsorted(edges, centre, side="right") - 1
    u = np.asarray(initial, float)[band]
    main = np.full(cells, 2.0)
    main[-1] = 1.0  # sealed floor
    out, now = [], 0.0
    steps_per_unit = 20000
    for t in times:
        n = max(1, int(round((t - now) * steps_per_unit)))
        dt = (t - now) / n
        r = cv * dt / h**2
        a = np.diag(1.0 + r * main) + np.diag(-r * np.ones(cells - 1), 1) + np.diag(-r * np.ones(cells - 1), -1)
        # dense banded solve: small enough (the test is of the series, not of speed)
        inv = np.linalg.inv(a)
        for _ in range(n):
            u = inv @ u
        now = t
        out.append([u[band == b].mean() for b in range(len(initial))])
    return np.array(out)


def test_terzaghi_layers_match_a_brute_force_diffusion():
    initial = [0.03, 0.07, 0.11, 0.14, 0.14, 0.15]  # a shaken ground's profile, top first
    edges = np.linspace(0.0, 0.06, 7)
    cv = 0.02  # m^2/s: T = 1 at 0.18 s
    times = [0.01, 0.05, 0.2]
    series = terzaghi_layers(initial, edges, cv, times)
    brute = finite_difference(initial, edges, cv, times, cells=600)
    # the FD's own error at 600 cells and dt 5e-5 s is below 1e-3 of the initial peak
    assert np.max(np.abs(series - brute)) < 2e-3 * 0.15, (series, brute)
    # the series at t = 0 returns the profile (2,000 terms: the band means to 1e-3)
    assert np.allclose(terzaghi_layers(initial, edges, cv, [0.0])[0], initial, atol=1e-3)


def test_a_uniform_profile_gives_terzaghis_average_degree():
    # Terzaghi's U_avg(T) for a uniform initial pressure: T = 0.197 at U = 0.5, 0.848 at 0.9
    # (the classical table, e.g. Craig's Soil Mechanics)
    edges = np.linspace(0.0, 1.0, 11)
    for T, degree in [(0.197, 0.5), (0.848, 0.9)]:
        u = terzaghi_layers(np.ones(10), edges, 1.0, [T])[0]
        assert 1.0 - u.mean() == pytest.approx(degree, abs=2e-3)
    s = settlement(np.ones(10), edges, 1.0, 0.01, [1e6])[0]
    assert s == pytest.approx(0.01, rel=1e-9)  # all pressure lost: mv u0 H


def test_bad_edges_are_refused():
    with pytest.raises(ValueError, match="one more than the bands"):
        terzaghi_layers([1.0, 1.0], [0.0, 1.0], 1.0, [0.1])
