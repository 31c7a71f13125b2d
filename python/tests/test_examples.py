"""The example scripts' own helpers (the scripts themselves run whole cases: minutes)."""

import importlib.util

import pytest

from conftest import ROOT


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "python" / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_drainage_scan_variant_is_the_paper_case_with_its_settings_as_overrides():
    scan = load("drainage_scan")
    case, overrides = scan.variant("case3", {"water.permeability_open": 1.0e6, "water.pore_solver": "implicit"})
    assert case == ROOT / "cases" / "paper" / "case3.toml"
    assert overrides == {"output.snapshot_interval": 0.001, "water.permeability_open": 1.0e6, "water.pore_solver": "implicit"}
    # the core takes them; a misspelt one is refused by its name
    import sandquake

    sim = sandquake.Simulation.from_case(case, overrides=overrides)
    assert sim.dt == 1.0e-6 and "pore_water" in sim.stages
    with pytest.raises(sandquake.CaseError, match=r"^--set water\.permeability_opn"):
        misspelt_case, misspelt = scan.variant("case3", {"water.permeability_opn": 1.0})
        sandquake.Simulation.from_case(misspelt_case, overrides=misspelt)


def test_drainage_scan_high_pass_removes_a_constant_and_blanks_the_ends():
    import numpy as np

    scan = load("drainage_scan")
    x = 3.0 + np.sin(np.linspace(0, 40 * np.pi, 2000))
    y = scan.high_passed(x, 100)
    assert np.isnan(y[:50]).all() and np.isnan(y[-49:]).all()
    # a sine with exactly one period per window has zero running mean: the high pass keeps it
    inner = ~np.isnan(y)
    assert np.allclose(y[inner], (x - 3.0)[inner], atol=2e-2)


def test_resistance_curve_variant_sets_the_amplitude_and_the_durations_as_overrides(tmp_path):
    rc = load("resistance_curve")
    case = ROOT / "cases" / "ground" / "small_loose_sine.toml"
    settings = rc.variant(case, 4.5, 20)
    # 20 cycles at 10 Hz: 2 s of shaking, and the run ends with it
    assert settings == {"motion.amplitude": 4.5, "motion.duration": 2.0, "simulation.duration": 2.0}
    argv = rc.command("sandquake", case, tmp_path / "a.h5", 2, settings)
    assert argv[:7] == ["sandquake", "run", str(case), "-o", str(tmp_path / "a.h5"), "--threads", "2"]
    assert argv[7:] == ["--set", "motion.amplitude=4.5", "--set", "motion.duration=2.0", "--set", "simulation.duration=2.0"]
