"""The package around the native module: importing it without the optional matplotlib, the
settings given beside a case as TOML value text (written by tomli-w), and the `Simulation`
constructors' wrappers."""

import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import sandquake
from sandquake import _toml


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)


def test_import_sandquake_works_without_matplotlib_and_plot_says_what_to_install():
    # None in sys.modules makes `import matplotlib` fail as if it were not installed
    done = _python(
        """
import sys
sys.modules["matplotlib"] = None
import sandquake
from sandquake import results, sweep, _arrays
assert sandquake.Simulation is not None and callable(sandquake.sweep)
try:
    import sandquake.plot
except ImportError as e:
    print("ImportError:", e)
else:
    raise SystemExit("sandquake.plot imported without matplotlib")
"""
    )
    assert done.returncode == 0, done.stderr + done.stdout
    assert "ImportError: sandquake.plot needs matplotlib: pip install 'sandquake[plot]' (or ./python[plot])" in done.stdout


def test_import_sandquake_does_not_import_matplotlib():
    done = _python("import sys, sandquake; print('matplotlib' in sys.modules)")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "False"


@pytest.mark.parametrize(
    "value, text",
    [
        (3.0, "3.0"),
        (3, "3"),
        (-1.0, "-1.0"),
        (1e-6, "1e-06"),
        (True, "true"),
        ("sine", '"sine"'),
        ('a "quoted" \\ word\nand a line', '"a \\"quoted\\" \\\\ word\\nand a line"'),
        ([1.5, 2], "[1.5, 2]"),
        ([[1, 2], ["a"]], '[[1, 2], ["a"]]'),
        ({"model": "linear", "stiffness": 1e4}, '{ model = "linear", stiffness = 10000.0 }'),
        ({"rows": 2, "grid": {"columns": [1, 2]}}, "{ rows = 2, grid = { columns = [1, 2] } }"),
        (np.float64(2.5), "2.5"),
        (np.int64(7), "7"),
        (np.bool_(False), "false"),
        (np.array([1.0, 2.0]), "[1.0, 2.0]"),
        (pathlib.PurePosixPath("/data/record.csv"), '"/data/record.csv"'),
    ],
)
def test_a_setting_is_one_line_of_toml_that_reads_back_as_the_value(value, text):
    got = _toml.value_text(value)
    assert got == text
    back = _toml.tomllib.loads(f"v = {got}")["v"]
    assert back == _toml.plain(value)


def test_a_long_table_stays_inline_and_nan_and_inf_are_toml_floats():
    big = {f"key_{k}": "a value of some length" for k in range(10)}
    got = _toml.value_text(big)
    assert got.startswith("{ ") and "\n" not in got and _toml.tomllib.loads(f"v = {got}")["v"] == big
    assert _toml.value_text(float("inf")) == "inf"
    assert math.isnan(_toml.tomllib.loads(f"v = {_toml.value_text(float('nan'))}")["v"])


def test_what_toml_cannot_hold_is_refused_by_its_key():
    with pytest.raises(TypeError, match="override motion.amplitude: None has no TOML value"):
        _toml.overrides({"motion.amplitude": None})
    with pytest.raises(TypeError, match="override water.x: setting value"):
        _toml.overrides({"water.x": object()})
    with pytest.raises(TypeError, match="dotted key as a string"):
        _toml.overrides({1: 2.0})
    assert _toml.overrides(None) == [] and _toml.overrides({}) == []
    assert _toml.overrides({"motion.type": "sine", "motion.amplitude": 3}) == [("motion.type", '"sine"'), ("motion.amplitude", "3")]


def test_sections_of_a_scene_from_arrays_are_written_as_nested_tables():
    from sandquake._arrays import DEFAULTS, to_toml

    text = to_toml({**DEFAULTS, "water": {"bulk_modulus": np.float64(2.4e3)}, "output": {"blocks": {"rows": 2, "columns": 1}}})
    case = _toml.tomllib.loads(text)
    assert case["contact"]["normal"] == {"model": "linear", "stiffness": 1.4e5}
    assert case["contact"]["damping"]["normal"] == 2.6 and case["simulation"]["dt"] == "auto"
    assert case["water"] == {"bulk_modulus": 2400.0} and case["output"]["blocks"] == {"rows": 2, "columns": 1}
    with pytest.raises(ValueError, match="contact.normal.model is given twice"):
        to_toml({"contact": {"normal": {"model": "linear"}}, "contact.normal": {"model": "hysteretic"}})


def test_the_sweep_command_reads_its_values_as_run_set_does():
    from sandquake._toml import read_value as _value  # what the sweep command calls

    assert [_value(v) for v in ["9", "9.0", "1e3", "true", '"sine"', "sine", "-1.5"]] == [9, 9.0, 1000.0, True, "sine", "sine", -1.5]
    assert type(_value("9")) is int and type(_value("9.0")) is float


def test_simulation_is_made_by_its_constructors_only():
    with pytest.raises(TypeError, match="from_case"):
        sandquake.Simulation()
    # the native class's own members are there (for help() and dir())
    for name in ["load", "step", "run", "positions", "roles", "contacts", "sample"]:
        assert hasattr(sandquake.Simulation, name), name
    assert "roles" in dir(sandquake.Simulation)
    assert not isinstance(object(), sandquake.Simulation)
    assert issubclass(sandquake._native.Simulation, sandquake.Simulation)
    assert "OutputError" in sandquake.__all__ and issubclass(sandquake.OutputError, sandquake.SandquakeError)
