"""Checkpoints from Python: `Simulation.save`/`load` goes on bit for bit, `resume_run` takes a
run further in its own file, and a file without a checkpoint is refused by name."""

import numpy as np
import pytest

import sandquake
from sandquake import results


def _state(s):
    return [s.positions, s.velocities, s.angular_velocities, s.forces, s.pores()["pressure"], s.pores()["water"]]


def test_a_loaded_simulation_goes_on_bit_for_bit(paper, tmp_path):
    # case 1: saturated, shaken; 3,000 steps after the save see pore rebuilds (every 1,000)
    s = sandquake.Simulation.from_case(str(paper / "case1.toml"))
    s.step(1500)
    path = tmp_path / "state.h5"
    s.save(str(path))
    s.step(3000)
    loaded = sandquake.Simulation.load(str(path), threads=2)
    assert loaded.steps == 1500 and loaded.duration == pytest.approx(s.duration) and loaded.stages == s.stages
    loaded.step(3000)
    for a, b in zip(_state(s), _state(loaded)):
        np.testing.assert_array_equal(a, b)
    assert loaded.energy() == s.energy()


def test_resume_run_takes_a_run_further_in_its_file(paper, tmp_path):
    whole, part = tmp_path / "whole.h5", tmp_path / "part.h5"
    sandquake.run_case(str(paper / "case2.toml"), str(whole), until=0.004)
    sandquake.run_case(str(paper / "case2.toml"), str(part), until=0.00255, checkpoint_interval=0.001)
    # a run's output holds its state too
    mid = sandquake.Simulation.load(str(part))
    assert mid.steps == 2550
    sandquake.resume_run(str(part), until=0.004)
    a, b = results.open_result(str(whole)), results.open_result(str(part))
    assert b.attrs["status"] == "complete" and b.attrs["steps"] == 4000
    for name in ("time", "porosity", "kinetic_energy", "block_porosity"):
        np.testing.assert_array_equal(a.series[name], b.series[name])
    assert len(a.snapshots) == len(b.snapshots)
    np.testing.assert_array_equal(a.snapshots[-1].position, b.snapshots[-1].position)


def test_a_file_without_a_checkpoint_is_refused(paper, tmp_path):
    out = tmp_path / "out.h5"
    sandquake.run_case(str(paper / "case2.toml"), str(out), until=0.001)
    with pytest.raises(sandquake.CheckpointError, match="no checkpoint"):
        sandquake.Simulation.load(str(out))
    with pytest.raises(sandquake.CheckpointError, match="no checkpoint"):
        sandquake.resume_run(str(out), until=0.002)


def test_load_warns_of_a_damaged_later_checkpoint_and_takes_the_one_before(paper, tmp_path):
    import h5py

    out = tmp_path / "out.h5"
    sandquake.run_case(str(paper / "case2.toml"), str(out), until=0.003, checkpoint_interval=0.001)
    with h5py.File(out, "r+") as f:
        g = f["checkpoint"]
        latest = max(("state_0", "state_1"), key=lambda k: g[k].attrs["step"])
        assert g[latest].attrs["step"] == 3000
        data = g[latest][()]
        data[len(data) // 2] ^= 0xFF
        g[latest][...] = data
    with pytest.warns(UserWarning, match="passed over"):
        s = sandquake.Simulation.load(str(out))
    assert s.steps == 2000
