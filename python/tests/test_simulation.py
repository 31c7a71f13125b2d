import numpy as np
import pytest

import sandquake
from sandquake import results


def test_arrays_have_shapes_dtypes_and_units(paper):
    s = sandquake.Simulation.from_case(str(paper / "case2.toml"))
    n = 192 + 47
    assert s.positions.shape == (n, 2) and s.positions.dtype == np.float64
    assert s.velocities.shape == (n, 2) and s.angular_velocities.shape == (n,)
    assert s.radii.shape == (n,) and s.roles.dtype == np.uint8 and s.forces.shape == (n, 2)
    grains = s.roles == 0
    assert grains.sum() == 192 and np.all(np.diff(s.roles) >= 0)
    # metres: radii 0.8-1.25 mm, the box 32 mm wide
    assert 0.8e-3 <= s.radii[grains].min() and s.radii[grains].max() <= 1.25e-3
    # (the laminar walls rest against their springs after the start's relaxation: within 1 um)
    assert -1e-6 <= s.positions[:, 0].min() and s.positions[:, 0].max() <= 0.0321 + 1e-6
    assert s.dt == 1e-6 and s.time == 0.0 and s.duration == pytest.approx(0.2)
    c = s.contacts()
    assert set(c) == {"i", "j", "normal_force", "tangential_force"}
    assert c["i"].dtype == np.uint32 and np.all(c["i"] < c["j"]) and np.all(c["normal_force"] > 0)
    assert s.pores() is None  # dry
    sample = s.sample()
    assert 0.1 < sample["porosity"] < 0.4 and sample["block_porosity"].shape == (6,)


def test_stepping_in_python_matches_the_cli(paper, tmp_path):
    out = tmp_path / "case2.h5"
    sandquake.run_case(str(paper / "case2.toml"), str(out), until=0.002)
    r = results.open_result(str(out))
    assert r.attrs["status"] == "complete" and r.attrs["steps"] == 2000
    s = sandquake.Simulation.from_case(str(paper / "case2.toml"))
    s.step(2000)
    last = r.snapshots[-1]
    assert last.time == pytest.approx(s.time)
    np.testing.assert_array_equal(last.position, s.positions)
    np.testing.assert_array_equal(last.velocity, s.velocities)


def test_energy_ledger_matches_the_cli_and_closes_per_stage(paper, tmp_path):
    out = tmp_path / "case1.h5"
    sandquake.run_case(str(paper / "case1.toml"), str(out), until=0.002)
    attrs = results.open_result(str(out)).attrs
    s = sandquake.Simulation.from_case(str(paper / "case1.toml"))
    s.step(2000)
    e = s.energy()
    assert set(e) == {"kinetic", "potential", "dissipated", "work_input", "residual", "residual_relative"}
    # the same run: the same ledger as the HDF5 root attributes, to the bit
    assert e["work_input"] == attrs["work_input"] and e["dissipated"] == attrs["dissipated_energy"]
    assert e["residual"] == attrs["energy_residual"] and e["residual_relative"] == attrs["energy_residual_relative"]
    assert abs(e["residual_relative"]) < 0.05
    stages = s.energy_by_stage()
    assert [d["stage"] for d in stages] == s.stages
    # the per-stage parts add up to the totals (kinetic is the particles', not a stage's)
    assert sum(d["dissipated"] for d in stages) == pytest.approx(e["dissipated"], rel=1e-12)
    assert sum(d["work_input"] for d in stages) == pytest.approx(e["work_input"], rel=1e-12)
    assert sum(d["potential"] for d in stages) == pytest.approx(e["potential"], rel=1e-12)
    by_name = {d["stage"]: d for d in stages}
    assert by_name["pore_water"]["potential"] >= 0.0  # the water's elastic energy
    assert by_name["contacts"]["dissipated"] > 0.0


def test_run_with_callback_and_every(paper):
    s = sandquake.Simulation.from_case(str(paper / "case2.toml"))
    seen = []
    s.run(until=0.003, every=500, callback=lambda sim: seen.append(sim.steps))
    assert seen == [500, 1000, 1500, 2000, 2500, 3000] and s.steps == 3000
    s2 = sandquake.Simulation.from_case(str(paper / "case2.toml"))
    s2.run(until=0.003, every=500, callback=lambda sim: sim.steps >= 1000)  # truthy stops
    assert s2.steps == 1000


def test_writes_take_effect(paper):
    s = sandquake.Simulation.from_case(str(paper / "case1.toml"))
    grain = 100
    before = s.positions[grain].copy()
    s.set_fixed([grain])
    assert s.fixed[grain] and not s.fixed[grain + 1]
    s.step(2000)
    np.testing.assert_array_equal(s.positions[grain], before)
    assert np.any(s.positions[grain + 1] != before)
    p = s.pores()
    u = np.linspace(-0.1, 0.1, p["area"].size)
    s.set_pore_pressure(u)
    np.testing.assert_allclose(s.pores()["pressure"], u, rtol=0, atol=1e-12)
    w = s.pores()["water"] * 1.0001
    s.set_pore_water(w)
    np.testing.assert_array_equal(s.pores()["water"], w)
    v = np.zeros_like(s.velocities)
    v[0] = [0.01, 0.0]
    s.set_velocities(v)
    np.testing.assert_array_equal(s.velocities, v)
    s.set_sine_motion(5.0, 50.0, 0.02)
    s.step(5000)
    assert abs(s.sample()["input_acceleration"]) > 0.1


def test_from_arrays_scene_runs_dry_and_saturated():
    # three grains resting above a bottom row of five disks
    r = 1e-3
    bottom = [[2 * r * k, 0.0] for k in range(5)]
    grains = [[2 * r, 2.2 * r], [3.05 * r, 4.0 * r], [5.0 * r, 2.3 * r]]
    pos = np.array(grains + bottom)
    roles = np.array([0] * 3 + [2] * 5, dtype=np.uint8)
    radii = np.full(len(pos), r)
    s = sandquake.from_arrays(pos, radii, roles, simulation={"duration": 0.01, "dt": "auto"})
    z0 = s.positions[:3, 1].copy()
    s.run()
    assert abs(s.time - 0.01) <= s.dt  # the nearest whole number of steps
    assert np.all(s.positions[:3, 1] < z0), "grains settle under gravity"
    wet = sandquake.from_arrays(
        pos,
        radii,
        roles,
        water={"bulk_modulus": 2.4e3, "permeability_open": 1e3, "permeability_contact": 1e2, "permeability_frame": 0.0, "initial_relaxation": 0.0},
    )
    assert "pore_water" in wet.stages and wet.pores() is not None
    wet.step(100)


def test_errors_are_typed(paper, tmp_path):
    with pytest.raises(sandquake.CaseError, match="contact.normal.stiffnes"):
        bad = (paper / "case2.toml").read_text().replace("stiffness = 1.4e5", "stiffnes = 1.4e5")
        sandquake.Simulation.from_toml(bad, base_dir=str(paper))
    with pytest.raises(sandquake.UnstableError, match="stability limit"):
        sandquake.Simulation.from_toml((paper / "case2.toml").read_text().replace("dt = 1.0e-6 ", "dt = 1.0e-4 "), base_dir=str(paper))
    with pytest.raises(sandquake.InputError):
        sandquake.Simulation.from_case(str(tmp_path / "missing.toml"))
    s = sandquake.Simulation.from_case(str(paper / "case2.toml"))
    with pytest.raises(sandquake.ArgumentError, match=r"\(N, 2\)"):
        s.set_velocities(np.zeros((3, 3)))
    with pytest.raises(sandquake.ArgumentError, match="no pore network"):
        s.set_pore_pressure(np.zeros(3))
    v = np.zeros_like(s.velocities)
    v[0] = [1.0e4, 0.0]  # ten metres per step
    s.set_velocities(v)
    with pytest.raises(sandquake.BlowUpError, match="particle 0"):
        s.step(10)
    assert issubclass(sandquake.BlowUpError, sandquake.SandquakeError)


def test_ctrl_c_stops_a_run_cleanly_between_chunks(paper):
    import signal

    s = sandquake.Simulation.from_case(str(paper / "case2.toml"))

    def interrupt(sim):
        if sim.steps == 1000:
            signal.raise_signal(signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        s.run(until=0.01, every=500, callback=interrupt)
        s.step(1)  # the pending signal is seen at the next check
    steps = s.steps
    assert 1000 <= steps <= 1500
    s.step(100)  # the simulation is intact and goes on
    assert s.steps == steps + 100


def test_array_properties_are_read_only_so_no_write_is_lost(paper):
    s = sandquake.Simulation.from_case(str(paper / "case2.toml"))
    for name in ["positions", "velocities", "angular_velocities", "radii", "roles", "forces", "fixed"]:
        a = getattr(s, name)
        assert not a.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            a[0] = a[1]
    for key, a in s.contacts().items():
        assert not a.flags.writeable, key
    # a write goes through a setter; a copy is the user's to change
    v = s.velocities.copy()
    v[0] = [0.01, 0.0]
    s.set_velocities(v)
    assert s.velocities[0, 0] == 0.01


def test_argument_errors_are_value_errors_and_no_builtin_is_shadowed(paper):
    assert issubclass(sandquake.ArgumentError, ValueError) and issubclass(sandquake.ArgumentError, sandquake.SandquakeError)
    s = sandquake.Simulation.from_case(str(paper / "case2.toml"))
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        s.set_velocities(np.zeros((3, 3)))
    # the interrupt error has its own name: Python's InterruptedError (an OSError) is not shadowed
    assert issubclass(sandquake.RunInterrupted, sandquake.SandquakeError)
    assert "InterruptedError" not in sandquake.__all__ and not hasattr(sandquake, "InterruptedError")
    namespace: dict = {}
    exec("from sandquake import *", namespace)
    assert "InterruptedError" not in namespace


def test_the_command_line_comes_with_the_package(paper):
    import os
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "sandquake", "check", str(paper / "case2.toml")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "case2.toml: ok" in done.stdout and "time-step limits" in done.stdout
    bad = subprocess.run([sys.executable, "-m", "sandquake", "check", str(paper / "missing.toml")], capture_output=True, text=True)
    assert bad.returncode == 2 and "missing.toml" in bad.stderr
    # pip installed the console script beside the interpreter
    script = os.path.join(os.path.dirname(sys.executable), "sandquake")
    assert os.path.exists(script), script
    version = subprocess.run([script, "--version"], capture_output=True, text=True)
    assert version.returncode == 0 and version.stdout.startswith("sandquake "), version


def test_a_simulation_steps_from_a_thread_pool(paper):
    from concurrent.futures import ThreadPoolExecutor

    sims = [sandquake.Simulation.from_case(str(paper / "case2.toml")) for _ in range(2)]
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda s: s.step(200), sims))
    # made in this thread, stepped in others, read back here: the same state either way
    assert all(s.steps == 200 for s in sims)
    np.testing.assert_array_equal(sims[0].positions, sims[1].positions)


def test_run_case_stops_on_ctrl_c_and_leaves_an_interrupted_file(paper, tmp_path):
    import signal
    import threading

    import h5py

    out = tmp_path / "case2.h5"
    # SIGINT half a second in, from a timer thread (Python runs the handler in the main thread)
    timer = threading.Timer(0.5, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sandquake.run_case(str(paper / "case2.toml"), str(out), until=20.0)
    finally:
        timer.cancel()
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] in ("interrupted", b"interrupted")
        assert 1 < len(f["series/time"]) and f["series/time"][-1] < 20.0
        stopped = float(f.attrs["time"])
    # the stop wrote a checkpoint: the run goes on from it
    assert sandquake.Simulation.load(str(out)).time == stopped
    sandquake.resume_run(str(out), until=stopped + 0.002)
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] in ("complete", b"complete")
        assert f["series/time"][-1] == pytest.approx(stopped + 0.002)


def test_a_recorded_motion_set_from_arrays_plays_as_the_same_sine(paper):
    a, b = (sandquake.Simulation.from_case(str(paper / "case2.toml")) for _ in range(2))
    a.set_sine_motion(5.0, 50.0, 0.02)
    # the sine's own samples (256 a period) as a record: the same motion
    t = np.arange(257) * (0.02 / 256)
    b.set_record_motion(t, 5.0 * np.sin(2 * np.pi * 50.0 * t))
    for _ in range(10):
        a.step(100)
        b.step(100)
        assert abs(a.sample()["input_acceleration"] - b.sample()["input_acceleration"]) < 1e-9 * 5.0
    with pytest.raises(sandquake.ArgumentError, match="increase strictly"):
        b.set_record_motion(np.array([0.0, 0.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="as many times as accelerations"):
        b.set_record_motion(np.array([0.0, 1.0]), np.zeros(3))
    # two nearly equal times would ask for 1e11 samples: refused, not allocated
    with pytest.raises(sandquake.ArgumentError, match="1e7 samples"):
        b.set_record_motion(np.array([0.0, 1e-9, 100.0]), np.zeros(3))


def test_roles_come_back_in_the_code_table_they_went_in():
    # three grains between two rigid walls of two disks each, above a bottom row of five
    r = 1e-3
    grains = [[3 * r, 2.2 * r], [4.05 * r, 4.0 * r], [6.0 * r, 2.3 * r]]
    walls = [[0.0, 2.2 * r], [0.0, 4.4 * r], [8 * r, 2.2 * r], [8 * r, 4.4 * r]]
    bottom = [[2 * r * k, 0.0] for k in range(5)]
    pos = np.array(grains + walls + bottom)
    roles = np.array([0] * 3 + [1] * 4 + [2] * 5, dtype=np.uint8)
    for walls_model in ["rigid", "laminar"]:
        s = sandquake.from_arrays(pos, np.full(len(pos), r), roles, frame={"walls": walls_model})
        # a rigid wall moves with the ground, but it is a wall: 1 in, 1 out
        np.testing.assert_array_equal(s.roles, roles, err_msg=walls_model)



def test_a_recorded_motion_from_a_csv_file_plays_as_its_arrays(paper, tmp_path):
    t = np.arange(257) * (0.02 / 256)
    g = 0.5 * np.sin(2 * np.pi * 50.0 * t)  # in g
    csv = tmp_path / "record.csv"
    csv.write_text("# a test record\ntime_s,accel_g\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t, g)) + "\n")
    a, b = (sandquake.Simulation.from_case(str(paper / "case2.toml")) for _ in range(2))
    a.set_record_motion(t, 9.81 * g)
    b.set_record_motion_csv(str(csv), "time_s", "accel_g", scale=9.81)
    for _ in range(5):
        a.step(100)
        b.step(100)
        assert a.sample()["input_acceleration"] == b.sample()["input_acceleration"]
    with pytest.raises(sandquake.InputError):
        b.set_record_motion_csv(str(tmp_path / "missing.csv"), "time_s", "accel_g")


def test_overrides_change_the_case_as_if_the_file_said_so(paper):
    case = paper / "case2.toml"  # its sine: 18 m/s^2, 50 Hz; six blocks
    base = sandquake.Simulation.from_case(case)
    weak = sandquake.Simulation.from_case(case, overrides={"motion.amplitude": 3.0, "output.blocks": {"rows": 2, "columns": 2}})
    base.step(2000)
    weak.step(2000)
    a, b = base.sample(), weak.sample()
    # the same sine (taper, baseline correction) at a sixth of the amplitude
    assert abs(a["input_acceleration"]) > 0.1
    assert b["input_acceleration"] == pytest.approx(a["input_acceleration"] * 3.0 / 18.0, rel=1e-9)
    # a dict is an inline table: the case gets a 2 x 2 block grid
    assert a["block_porosity"].shape == (6,) and b["block_porosity"].shape == (4,)


def test_overrides_apply_to_a_scene_from_arrays_too():
    # three 1 mm grains above a bottom row; a string: the automatic step instead of the fixed one
    r = 1e-3
    pos = np.array([[2 * r, 2.2 * r], [3.05 * r, 4.0 * r], [5.0 * r, 2.3 * r]] + [[2 * r * k, 0.0] for k in range(5)])
    roles = np.array([0] * 3 + [2] * 5, dtype=np.uint8)
    fixed = {"duration": 0.01, "dt": 1.0e-6}
    assert sandquake.from_arrays(pos, np.full(8, r), roles, simulation=fixed).dt == 1.0e-6
    auto = sandquake.from_arrays(pos, np.full(8, r), roles, simulation=fixed, overrides={"simulation.dt": "auto"})
    assert 0.0 < auto.dt != 1.0e-6
    with pytest.raises(sandquake.CaseError, match=r"^--set simulation\.duration=-1\.0"):
        sandquake.from_arrays(pos, np.full(8, r), roles, overrides={"simulation.duration": -1.0})


def test_a_refused_override_is_a_case_error_naming_it(paper):
    case = paper / "case2.toml"
    with pytest.raises(sandquake.CaseError, match=r"^--set contact\.tangential\.friction=-1\.0"):
        sandquake.Simulation.from_case(case, overrides={"contact.tangential.friction": -1.0})
    # a misspelt key is the override's, not a line of the file
    with pytest.raises(sandquake.CaseError, match=r"^--set motion\.amplitud=3\b"):
        sandquake.Simulation.from_case(case, overrides={"motion.amplitud": 3})
    with pytest.raises(sandquake.CaseError, match=r"--set"):
        sandquake.Simulation.from_toml(case.read_text(), base_dir=paper, overrides={"motion amplitude": 3.0})
    with pytest.raises(TypeError, match="mapping"):
        sandquake.Simulation.from_case(case, overrides=[("motion.amplitude", "3.0")])
    with pytest.raises(TypeError, match="motion.amplitude"):
        sandquake.Simulation.from_case(case, overrides={"motion.amplitude": None})


def test_run_case_applies_overrides_and_the_file_records_them(paper, tmp_path):
    import h5py

    out = tmp_path / "case2.h5"
    sandquake.run_case(paper / "case2.toml", out, until=0.002, overrides={"output.snapshot_interval": 0.0005, "motion.amplitude": 9.0})
    with results.open_result(out) as r:
        assert r.path == str(out)
        # snapshots every 0.5 ms instead of the file's 10 ms: at 0, 0.5, 1, 1.5 and 2 ms
        assert [s.time for s in r.snapshots] == pytest.approx([0.0, 0.0005, 0.001, 0.0015, 0.002])
        overrides = r.attrs["case_overrides"].splitlines()
        assert overrides == ["output.snapshot_interval=0.0005", "motion.amplitude=9.0"], overrides
        assert "amplitude = 9.0" in r.attrs["case_toml"]
        s = r.snapshots[-1]
        # the particles' roles, as the simulation has them; `kind` is their old name
        sim = sandquake.Simulation.from_case(paper / "case2.toml")
        np.testing.assert_array_equal(s.role, sim.roles)
        assert s.kind is s.role
    with h5py.File(out, "r") as f:
        assert "role" in f["snapshots/000000"] and "kind" not in f["snapshots/000000"]


def test_paths_may_be_pathlib_paths(paper, tmp_path):
    s = sandquake.Simulation.from_case(paper / "case2.toml")
    s.step(100)
    s.save(tmp_path / "state.h5")
    back = sandquake.Simulation.load(tmp_path / "state.h5")
    assert back.steps == 100
    np.testing.assert_array_equal(back.positions, s.positions)
    t = sandquake.Simulation.from_toml((paper / "case2.toml").read_text(), base_dir=paper)
    assert isinstance(t, sandquake.Simulation) and t.dt == s.dt
    csv = tmp_path / "record.csv"
    csv.write_text("time_s,accel\n" + "".join(f"{k * 0.001!r},{float(k % 2)!r}\n" for k in range(20)))
    s.set_record_motion_csv(csv, "time_s", "accel")
    with pytest.raises(sandquake.InputError, match="missing.toml"):
        sandquake.Simulation.from_case(tmp_path / "missing.toml")


def _advisory(seen):
    """The warnings of the advisory time-step limit among warnings `seen`."""
    return [w for w in seen if "advisory limit" in str(w.message)]


def test_warnings_arrive_as_user_warnings(paper, tmp_path):
    import warnings

    # case 2 keeps Table 2's dt = 1e-6 s above the advisory limit of the paper packing's
    # lightest grains among six neighbours (about 7e-7 s), and says why (simulation.dt_reason):
    # no warning. Without the reason the same step is kept, and warned of.
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        sandquake.Simulation.from_case(paper / "case2.toml")
    assert _advisory(seen) == [], [str(w.message) for w in seen]
    text = "".join(line for line in (paper / "case2.toml").read_text().splitlines(keepends=True) if not line.startswith("dt_reason"))
    assert text.count("\ndt = 1.0e-6") == 1 and "dt_reason" not in text
    with pytest.warns(UserWarning, match="advisory limit"):
        sandquake.Simulation.from_toml(text, base_dir=paper)
    # and from a run, the packing file given beside the case (a path is a string setting)
    case = tmp_path / "no_reason.toml"
    case.write_text(text)
    with pytest.warns(UserWarning, match="advisory limit"):
        sandquake.run_case(case, tmp_path / "no_reason.h5", until=0.0005, overrides={"packing.file": paper / "packing.toml"})
    with results.open_result(tmp_path / "no_reason.h5", snapshots=False) as r:
        assert r.attrs["status"] == "complete"


def test_a_scene_from_arrays_warns_of_a_fixed_step_above_the_advisory_limit():
    import warnings

    # three 1 mm grains above a bottom row: the binding limit (two lightest grains' normal
    # contact) is about 3.9e-6 s, the advisory one (a grain among six) about 1.4e-6 s
    r = 1e-3
    pos = np.array([[2 * r, 2.2 * r], [3.05 * r, 4.0 * r], [5.0 * r, 2.3 * r]] + [[2 * r * k, 0.0] for k in range(5)])
    roles = np.array([0] * 3 + [2] * 5, dtype=np.uint8)
    radii = np.full(len(pos), r)
    with pytest.warns(UserWarning, match="advisory limit"):
        s = sandquake.from_arrays(pos, radii, roles, simulation={"duration": 0.01, "dt": 2.5e-6})
    assert s.dt == 2.5e-6
    for quiet in [
        dict(simulation={"duration": 0.01, "dt": 2.5e-6}, overrides={"simulation.dt_reason": "a test"}),
        dict(simulation={"duration": 0.01, "dt": "auto"}),
    ]:
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            sandquake.from_arrays(pos, radii, roles, **quiet)
        assert _advisory(seen) == [], quiet


def test_an_output_that_cannot_be_written_is_an_output_error(paper, tmp_path):
    assert issubclass(sandquake.OutputError, sandquake.SandquakeError) and not issubclass(sandquake.OutputError, sandquake.InputError)
    # refused before the run is prepared: nothing is lost
    with pytest.raises(sandquake.OutputError, match="is a directory"):
        sandquake.run_case(paper / "case2.toml", tmp_path, until=0.001)
    with pytest.raises(sandquake.OutputError, match="does not exist"):
        sandquake.run_case(paper / "case2.toml", tmp_path / "no_such_dir" / "out.h5", until=0.001)
    # an input that cannot be read stays an InputError
    with pytest.raises(sandquake.InputError, match="missing.toml"):
        sandquake.run_case(tmp_path / "missing.toml", tmp_path / "out.h5")


def test_seepage_gives_the_networks_conductivity_and_refuses_a_dry_scene(paper):
    # case 1 (the paper's law): a Darcy coefficient, no conductivity (the law has no thickness)
    s = sandquake.Simulation.from_case(str(paper / "case1.toml"))
    seep = s.seepage(1.0)
    assert seep["darcy_coefficient"] > 0 and seep["hydraulic_conductivity"] is None
    assert seep["inflow"] == pytest.approx(seep["outflow"], rel=1e-9)
    assert len(seep["pressure"]) == len(s.pores()["area"]) and not seep["pressure"].flags.writeable
    # the Darcy option on the same box: the conductivity asked for, K = rho_w g t D
    text = (paper / "case1.toml").read_text()
    text = "\n".join(line for line in text.splitlines() if not line.startswith("permeability_"))
    # (the explicit flow is refused: a sand's links relax a pore far faster than dt)
    text = text.replace('pore_solver = "explicit"', 'pore_solver = "implicit"')
    text += '\n[water.conductance]\nmodel = "darcy"\nhydraulic_conductivity = 2.0e-3\nviscosity = 1.0e-3\nthickness = 2.0e-3\nresidual_aperture = 1.0e-6\n'
    d = sandquake.Simulation.from_toml(text, base_dir=str(paper)).seepage(1.0)
    assert d["hydraulic_conductivity"] == pytest.approx(2.0e-3, rel=1e-6)
    assert d["hydraulic_conductivity"] == pytest.approx(1000.0 * 9.81 * 2.0e-3 * d["darcy_coefficient"], rel=1e-12)
    assert d["conductance_scale"] > 1.0
    with pytest.raises(ValueError, match="no pore network"):
        sandquake.Simulation.from_case(str(paper / "case2.toml")).seepage()


def test_ground_stiffness_is_rayleighs_frequency_of_the_static_deflection(paper):
    s = sandquake.Simulation.from_case(str(paper / "case1.toml"))
    g = s.ground_stiffness()
    # a uniform layer of the measured G has V_s / 4H within 2 % of Rayleigh's estimate
    vs = (g["shear_modulus"] / g["mass_per_area"]) ** 0.5
    assert g["shear_frequency"] == pytest.approx(vs / (4.0 * g["depth"]), rel=0.02)
    assert g["constrained_modulus"] > g["shear_modulus"] > 0
    assert g["grains"] + g["left_out"] == int((s.roles == 0).sum())
