"""sandquake.lab: element tests as pandas tables (small versions of cases/element/)."""

import math

import numpy as np

import pytest

pd = pytest.importorskip("pandas")

import sandquake.lab as lab

import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]

CSS = ROOT / "cases" / "element" / "css_loose.toml"
SMALL = {"sample.grains": 300, "test.max_cycles": 1.0, "test.half_period": 2e-3}


def test_cyclic_simple_shear_returns_the_cell_series_with_r_u_and_the_cycles():
    t = lab.cyclic_simple_shear(CSS, csr=0.2, overrides=SMALL)
    for column in ["time", "sxx", "syy", "tau", "gamma", "area", "void_ratio", "coordination", "inertial_number", "r_u"]:
        assert column in t.columns
    assert t["r_u"].iloc[0] == 0.0 and t["gamma"].iloc[0] == 0.0
    # constant volume: the area never changes
    assert (t["area"] - t["area"].iloc[0]).abs().max() <= 1e-12 * t["area"].iloc[0]
    assert 0.5 < t.attrs["sigma_v0"] < 0.7
    assert t.attrs["cycles"] > 0
    # each criterion reached or NaN
    for key in ["cycles_to_ru", "cycles_to_strain"]:
        v = t.attrs[key]
        assert math.isnan(v) or 0 <= v <= t.attrs["cycles"] + 1e-12


def test_isotropic_compression_is_the_sample_alone(tmp_path):
    t = lab.isotropic_compression(CSS, output=tmp_path / "iso.h5", overrides={"sample.grains": 300})
    assert len(t) == 1
    assert abs(t.attrs["mean_stress_prepared"] - 0.6) <= 0.006
    assert t.attrs["unbalanced_force_prepared"] <= 1e-3
    assert (tmp_path / "iso.h5").exists()


def test_read_refuses_a_file_that_is_not_an_element_test(tmp_path):
    import h5py

    p = tmp_path / "other.h5"
    with h5py.File(p, "w") as f:
        f.attrs["kind"] = "ground"
    with pytest.raises(ValueError, match="not an element test"):
        lab.read(p)


BIAXIAL = ROOT / "cases" / "element" / "biaxial_loose.toml"


def test_biaxial_gives_the_friction_angle_and_the_volumetric_strain():
    t = lab.biaxial(BIAXIAL, overrides={"sample.grains": 300, "test.max_strain": 0.02})
    for column in ["eps_a", "eps_v", "t", "p", "phi"]:
        assert column in t.columns
    assert t["eps_a"].iloc[0] == 0.0 and 0.02 <= t["eps_a"].iloc[-1] < 0.0201
    # the run's peak is the largest running mean of the table's angle over 1 % of axial strain
    ea, phi = t["eps_a"].to_numpy(), t["phi"].to_numpy()
    means = [phi[np.abs(ea - x) <= 0.005].mean() for x in ea]
    assert abs(max(means) - t.attrs["peak_friction_angle"]) < 1e-6
    assert abs(t.attrs["lateral_error_mean"]) < 0.02


def test_a_sample_is_made_at_a_target_relative_density():
    small = {"sample.grains": 300}
    e_min, e_max = lab.void_ratio_limits(CSS, overrides=small)
    assert e_min < e_max
    t = lab.sample_at_relative_density(CSS, 0.5, e_min, e_max, tolerance=0.05, max_trials=6, overrides=small)
    assert t.attrs["reached"], t
    # the chosen trial's Dr is its own e's, by the definition
    assert abs(t.attrs["relative_density"] - (e_max - t.attrs["void_ratio"]) / (e_max - e_min)) < 1e-12
    assert abs(t.attrs["relative_density"] - 0.5) <= 0.05
    assert 0.0 < t.attrs["preparation_friction"] < 1.0


def test_a_density_the_friction_search_misses_is_tried_again_on_new_gases():
    # three friction trials cannot reach Dr 0.5 within 0.005 (e scatters more than that with the
    # gas); the search then makes the nearest trial's friction again on the next gases, in
    # order, until one is within the tolerance or the seeds run out, and keeps the nearest
    small = {"sample.grains": 300}
    e_min, e_max = lab.void_ratio_limits(CSS, overrides=small)
    t = lab.sample_at_relative_density(CSS, 0.5, e_min, e_max, tolerance=0.005, max_trials=3, seeds=3, overrides=small)
    base = int(t["seed"].iloc[0])
    friction_trials = t.iloc[:3]
    assert (friction_trials["seed"] == base).all()
    again = t.iloc[3:]
    assert 1 <= len(again) <= 3, t
    nearest = friction_trials.iloc[(friction_trials["relative_density"] - 0.5).abs().argmin()]
    assert (again["preparation_friction"] == nearest["preparation_friction"]).all()
    assert list(again["seed"]) == list(range(base + 1, base + 1 + len(again)))
    # the gases differ: their samples' e are not all the same
    assert again["void_ratio"].nunique() == len(again) or len(again) == 1
    off = (t["relative_density"] - 0.5).abs()
    assert t.attrs["relative_density"] == t["relative_density"].iloc[off.argmin()]
    assert t.attrs["seed"] == int(t["seed"].iloc[off.argmin()])
    assert t.attrs["reached"] == (off.min() <= 0.005)
    # the search stopped at the first gas within the tolerance, or ran out
    if t.attrs["reached"]:
        assert off.iloc[-1] <= 0.005
    else:
        assert len(again) == 3
