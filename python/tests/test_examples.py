"""The example scripts' own helpers (the scripts themselves run whole cases: minutes)."""

import importlib.util

import pytest

from conftest import ROOT


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "python" / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_drainage_scan_variant_sets_each_key_once_and_keeps_the_comments(tmp_path):
    scan = load("drainage_scan")
    case = scan.variant("case3", tmp_path, permeability_open="1.000e+06", pore_solver='"implicit"')
    text = case.read_text()
    assert "permeability_open = 1.000e+06    # 1/s, k1" in text
    assert 'pore_solver = "implicit"    #' in text
    assert str((ROOT / "cases" / "paper" / "packing.toml").resolve()) in text
    # the variant is a valid case: the native parser accepts it
    import sandquake

    sim = sandquake.Simulation.from_case(str(case))
    assert sim.dt == 1.0e-6
    with pytest.raises(ValueError, match="'no_such_key' found 0 times"):
        scan.with_settings(text, no_such_key=1)
    with pytest.raises(ValueError, match="'duration' found 2 times"):
        scan.with_settings(text, duration=1.0)


def test_drainage_scan_high_pass_removes_a_constant_and_blanks_the_ends():
    import numpy as np

    scan = load("drainage_scan")
    x = 3.0 + np.sin(np.linspace(0, 40 * np.pi, 2000))
    y = scan.high_passed(x, 100)
    assert np.isnan(y[:50]).all() and np.isnan(y[-49:]).all()
    # a sine with exactly one period per window has zero running mean: the high pass keeps it
    inner = ~np.isnan(y)
    assert np.allclose(y[inner], (x - 3.0)[inner], atol=2e-2)


def test_resistance_curve_variant_changes_the_amplitude_and_durations_of_their_sections_only(tmp_path):
    rc = load("resistance_curve")
    case = ROOT / "cases" / "ground" / "small_loose_sine.toml"
    path = rc.variant(case, 4.5, 20, tmp_path)
    text = path.read_text()
    import tomllib

    parsed = tomllib.loads(text)
    assert parsed["motion"]["amplitude"] == 4.5
    # 20 cycles at 10 Hz: 2 s of shaking, and the run ends with it
    assert parsed["motion"]["duration"] == 2.0 and parsed["simulation"]["duration"] == 2.0
    assert parsed["packing"]["file"] == str((ROOT / "cases" / "ground" / "packing_small_loose.toml").resolve())
    # everything else as in the case, comments included
    assert parsed["water"] == tomllib.loads(case.read_text())["water"]
    assert "frequency = 10.0            # Hz" in text
