import matplotlib

matplotlib.use("Agg")

import numpy as np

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
