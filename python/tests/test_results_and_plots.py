import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import sandquake
from sandquake import plot, results


def test_results_and_figures_render_without_a_display(paper, tmp_path):
    out = tmp_path / "case1.h5"
    sandquake.run_case(str(paper / "case1.toml"), str(out), until=0.02)
    r = results.open_result(str(out))
    assert r.saturated and r.series["block_excess_pore_pressure"].shape == (r.time.size, 6)
    assert r.time.size == 201 and r.attrs["status"] == "complete"
    snap = r.snapshots[-1]
    assert snap.pores is not None and snap.pores["centroid"].shape[1] == 2
    for name, fig in [
        ("particles.png", plot.particles(snap)),
        ("pressures.png", plot.block_pressures(r)),
        ("porosity.png", plot.porosity([("case 1", r)])),
        ("live.png", plot.particles(sandquake.Simulation.from_case(str(paper / "case2.toml")))),
    ]:
        path = tmp_path / name
        fig.savefig(path, dpi=60)
        assert path.stat().st_size > 5000, name


def test_error_vs_runtime_plot_from_a_convergence_csv(tmp_path):
    csv = tmp_path / "conv.csv"
    csv.write_text(
        "knob,variant,dt_s,steps,wall_time_s,position_error_over_mean_radius,pressure_error_relative,porosity_error\n"
        "reference,VelocityVerlet dt=1.25e-7,1.25e-7,32000,0.17,0,0,0\n"
        "dt,VelocityVerlet dt=1e-6,1e-6,4000,0.02,7.9e-8,0,1.3e-9\n"
        "dt,VelocityVerlet dt=5e-7,5e-7,8000,0.04,3.4e-8,0,5.4e-10\n"
        "dt,SymplecticEuler dt=1e-6,1e-6,4000,0.02,1.9e-7,0,3.8e-9\n"
        "dt,SymplecticEuler dt=5e-7,5e-7,8000,0.04,9.3e-8,0,1.8e-9\n"
    )
    fig = plot.error_vs_runtime(str(csv))
    assert len(fig.axes[0].lines) == 2
    fig.savefig(tmp_path / "e.png", dpi=60)
    assert (tmp_path / "e.png").stat().st_size > 3000


def test_layer_figures_render_from_a_saturated_run(paper, tmp_path):
    out = tmp_path / "case1.h5"
    sandquake.run_case(str(paper / "case1.toml"), str(out), until=0.02)
    r = results.open_result(str(out))
    # the layers the case file asks for by default: five, bottom up, with r_u = u / sigma'_v0
    assert r.layers is not None and len(r.layers["depth"]) == 5
    assert r.series["layer_r_u"].shape == (r.time.size, 5)
    np.testing.assert_array_equal(r.series["layer_r_u"], r.series["layer_excess_pore_pressure"] / r.layers["initial_sigma_v"])
    assert r.layers["surface_height"] == r.layers["z_top"][-1] and np.all(np.diff(r.layers["depth"]) < 0)
    snap = r.snapshots[-1]
    for name, fig in [
        ("r_u.png", plot.layer_r_u(r)),
        ("profiles.png", plot.r_u_profiles(r, [0.0, 0.01, 0.02])),
        ("settlement.png", plot.settlement([("case 1", r)])),
        ("field.png", plot.pore_pressure_field(snap)),
        ("reconsolidation.png", plot.reconsolidation(r, 0.01, cv=1e-3, mv=1e-2, storage=1e-4, fitted_cv=3e-3)),
    ]:
        path = tmp_path / name
        fig.savefig(path, dpi=60)
        assert path.stat().st_size > 5000, name


def test_seed_curve_and_the_generation_plot():
    # Seed et al. (1975): r_u = 1/2 at N/N_L = 2^-alpha, 0 at 0 and 1 at 1
    np.testing.assert_allclose(plot.seed_curve(np.array([0.0, 0.5 ** 0.7, 1.0])), [0.0, 0.5, 1.0], atol=1e-12)
    t = np.linspace(0.0, 2.0, 2001)
    r_u = np.clip(t, 0.0, 1.0)[:, None] * np.ones((1, 3))
    r = results.Result(path="synthetic", attrs={}, series={"time": t, "layer_r_u": r_u}, layers={"depth": np.array([3.0, 2.0, 1.0])})
    fig = plot.generation_curve([("linear", r, 1, 10.0, 0.0)])
    # r_u = t: its one-period (0.1 s) mean reaches 0.95 over [0.9, 1.0] s, centred at 0.95 s, so
    # N_L = 9.5 cycles at 10 Hz; the line runs from 0 to N/N_L = 1
    line = fig.axes[0].lines[1]
    assert "N_L = 9.5" in line.get_label(), line.get_label()
    assert abs(line.get_xdata()[-1] - 1.0) < 1e-9 and line.get_ydata()[-1] >= 0.95


def test_cycles_to_liquefaction_and_the_resistance_curve():
    t = np.linspace(0.0, 2.0, 2001)
    # layer 0 never liquefies; layer 1's r_u = t reaches 0.95 (one-period mean) at 9.5 cycles
    r_u = np.stack([0.5 * np.clip(t, 0.0, 1.0), np.clip(t, 0.0, 1.0)], axis=1)
    r = results.Result(path="synthetic", attrs={}, series={"time": t, "layer_r_u": r_u}, layers={"depth": np.array([2.0, 1.0])})
    n_l, _, mean = plot.cycles_to_liquefaction(r, 1, 10.0)
    assert abs(n_l - 9.5) < 1e-9 and mean.max() <= 1.0
    assert np.isnan(plot.cycles_to_liquefaction(r, 0, 10.0)[0])
    # with the shaking starting at 0.5 s the same crossing is 4.5 cycles in
    assert abs(plot.cycles_to_liquefaction(r, 1, 10.0, start=0.5)[0] - 4.5) < 1e-9
    fig = plot.resistance_curve({"r_u = 0.95": [(3.0, 9.5), (4.5, 4.0), (1.5, float("nan"))], "r_u = 0.8": [(1.5, 12.0), (3.0, 3.0)]}, shaken_cycles=20)
    liquefied, not_liquefied, second = fig.axes[0].lines[:3]
    np.testing.assert_allclose(liquefied.get_xdata(), [9.5, 4.0])
    np.testing.assert_allclose(not_liquefied.get_xdata(), [20.0])
    np.testing.assert_allclose(not_liquefied.get_ydata(), [1.5 / 9.81])
    np.testing.assert_allclose(second.get_xdata(), [12.0, 3.0])


def test_verification_figures_from_their_csvs(tmp_path):
    seep = tmp_path / "seepage.csv"
    h = np.linspace(0.001, 0.06, 300)
    seep.write_text("# heights; Darcy coefficient 1e-8 m^3/(N s), R^2 1\nheight,pressure,area\n" + "\n".join(f"{z},{1 - z / 0.06},1e-7" for z in h) + "\n")
    fig = plot.seepage_profile([("line", str(seep))])
    binned = fig.axes[0].lines[1]
    # the binned means of an exact straight line lie on it
    np.testing.assert_allclose(binned.get_xdata(), 1 - binned.get_ydata() / 60.0, atol=0.01)
    assert "1.00e-08" in binned.get_label()
    cons = tmp_path / "consolidation.csv"
    cons.write_text("# T\ntime_factor,depth_fraction,network,terzaghi\n0.2,0.5,0.6,0.6\n0.2,0.9,0.75,0.75\n")
    fig = plot.consolidation(str(cons))
    series = fig.axes[0].lines[0]
    # Terzaghi's series at T = 0.2 on the sealed floor: 4/pi e^(-pi^2/20) - 4/(3 pi) e^(-9 pi^2/20)
    # + ... = 0.7722
    assert abs(series.get_xdata()[-1] - 0.7722) < 5e-4
    und = tmp_path / "undrained.csv"
    und.write_text("# u\ntime,sealed,dry,pore_area_strain\n0,0.2,0.2,0\n0.1,0.2,0.199,1e-6\n")
    fig = plot.undrained_porosity(str(und))
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), [0.0, -0.001], atol=1e-15)


def test_block_pressures_lay_out_any_block_grid():
    t = np.linspace(0.0, 0.1, 101)
    u = np.arange(12)[None, :] * np.ones((101, 1))
    r = results.Result(path="synthetic", attrs={}, series={"time": t, "block_excess_pore_pressure": u}, blocks=(4, 3))
    fig = plot.block_pressures(r)
    assert len(fig.axes) == 12
    # block 1 (index 0) sits bottom left, block 12 top right
    titled = {ax.get_title(): ax for ax in fig.axes}
    bottom_left, top_right = fig.axes[9], fig.axes[2]
    assert bottom_left.get_title() == "block 1" and top_right.get_title() == "block 12", sorted(titled)
    assert bottom_left.lines[0].get_ydata()[0] == 0.0 and top_right.lines[0].get_ydata()[0] == 11.0


def test_open_result_is_lazy_keeps_every_attribute_and_closes_as_a_context_manager(paper, tmp_path):
    out = tmp_path / "case2.h5"
    sandquake.run_case(str(paper / "case2.toml"), str(out), until=0.02)
    import h5py

    with h5py.File(out, "r") as f:
        file_attrs = set(f.attrs)
        snap_attrs = dict(f["snapshots/000001"].attrs)
        position = f["snapshots/000001/position"][()]
    with results.open_result(str(out)) as r:
        assert set(r.attrs) == file_attrs
        # nothing read yet: the snapshots hold their groups, the series their datasets
        s = r.snapshots[1]
        assert s._arrays == {} and r.series._read == {}
        assert s.step == snap_attrs["step"] and s.ground_displacement == snap_attrs["ground_displacement"]
        np.testing.assert_array_equal(s.position, position)
        assert set(s._arrays) == {"position"}
        porosity = r.series["porosity"]
    assert not r.file.id.valid, "the with block closed the file"
    # what was read stays usable
    assert porosity.shape == (201,) and s.position.shape == position.shape


def test_plot_leaves_matplotlibs_global_state_alone():
    import subprocess
    import sys

    code = """
import matplotlib
matplotlib.use("svg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
from sandquake import plot, results
assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
t = np.linspace(0.0, 1.0, 11)
r = results.Result(path="synthetic", attrs={}, series={"time": t, "porosity": 0.2 + 0 * t})
fig = plot.porosity([("a", r)])
assert plt.get_fignums() == [], plt.get_fignums()
assert type(fig).__name__ == "Figure"
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def _hand_made_file(path, role_name):
    """A minimal output file of one snapshot of three particles, its roles under `role_name`."""
    import h5py

    with h5py.File(path, "w") as f:
        f.attrs["status"] = "complete"
        f.create_group("series").create_dataset("time", data=np.array([0.0]))
        g = f.create_group("snapshots").create_group("000000")
        g.attrs["time"] = 0.0
        g.attrs["step"] = 0
        g["position"] = np.array([[0.0, 1e-3], [2e-3, 1e-3], [1e-3, 0.0]])
        g["velocity"] = np.zeros((3, 2))
        g["radius"] = np.full(3, 1e-3)
        g[role_name] = np.array([0, 1, 2], dtype=np.uint8)
        g["contact_i"] = np.array([0], dtype=np.uint32)
        g["contact_j"] = np.array([2], dtype=np.uint32)
        g["normal_force"] = np.array([1.0])
        g["tangential_force"] = np.array([0.0])


def test_snapshot_roles_read_from_role_or_from_kind_in_older_files(tmp_path):
    for name in ["role", "kind"]:
        path = tmp_path / f"{name}.h5"
        _hand_made_file(path, name)
        with results.open_result(path) as r:
            s = r.snapshots[0]
            np.testing.assert_array_equal(s.role, [0, 1, 2], err_msg=name)
            assert s.kind is s.role, name
            # the figure colours grains by role: drawn from either file
            fig = plot.particles(s)
            assert len(fig.axes[0].collections) >= 2, name
    # made by hand under either name, read as `role`
    assert results.Snapshot(0.0, kind=np.array([0, 2])).role.tolist() == [0, 2]
    assert results.Snapshot(0.0, role=np.array([0, 1])).kind.tolist() == [0, 1]
    with pytest.raises(TypeError, match="not both"):
        results.Snapshot(0.0, role=np.array([0]), kind=np.array([0]))
