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
