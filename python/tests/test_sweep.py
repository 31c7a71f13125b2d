"""Parameter sweeps on dask.distributed (`sandquake.sweep`)."""

import pytest

import sandquake
from sandquake.sweep import _overrides, variants

pytest.importorskip("distributed")
pytest.importorskip("pandas")


def test_variants_and_their_overrides():
    assert variants({"a.x": [1, 2], "b.y": [3, 4]}) == [{"a.x": 1, "b.y": 3}, {"a.x": 1, "b.y": 4}, {"a.x": 2, "b.y": 3}, {"a.x": 2, "b.y": 4}]
    # the settings go to the core as TOML value text, the case file untouched
    assert _overrides({"motion.amplitude": 1.5, "output.layers": 4, "water.pore_solver": "implicit", "simulation.allow_unstable": True}) == [
        ("motion.amplitude", "1.5"),
        ("output.layers", "4"),
        ("water.pore_solver", '"implicit"'),
        ("simulation.allow_unstable", "true"),
    ]
    with pytest.raises(KeyError, match="with its table"):
        _overrides({"amplitude": 1.5})
    with pytest.raises(TypeError, match="motion.amplitude"):
        _overrides({"motion.amplitude": None})


def test_a_key_without_its_table_is_refused_before_any_work(paper, tmp_path):
    class NoCluster:
        def submit(self, *args, **kwargs):
            raise AssertionError("a variant was submitted")

    with pytest.raises(KeyError, match="'amplitude': give the key with its table"):
        sandquake.sweep(str(paper / "case1.toml"), grid={"motion.duration": [0.1], "amplitude": [1.5, 3.0]}, client=NoCluster(), output_dir=str(tmp_path))
    with pytest.raises(FileNotFoundError, match="nosuch.toml"):
        sandquake.sweep(paper / "nosuch.toml", grid={"motion.amplitude": [1.5]}, client=NoCluster(), output_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_a_two_by_two_sweep_on_a_local_cluster_gives_four_rows_and_an_invalid_variant_is_an_error_row(paper, tmp_path):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
        table = sandquake.sweep(
            str(paper / "case1.toml"),
            # friction -1 is refused by the case schema: those two variants fail
            grid={"motion.amplitude": [9.0, 18.0], "contact.tangential.friction": [0.5, -1.0]},
            client=client,
            output_dir=str(tmp_path),
            until=0.005,
        )
    assert len(table) == 4
    for column in ["motion.amplitude", "contact.tangential.friction", "status", "largest_r_u", "porosity_change", "wall_time_s", "output", "error"]:
        assert column in table.columns, column
    ok = table[table["contact.tangential.friction"] == 0.5]
    bad = table[table["contact.tangential.friction"] == -1.0]
    assert list(ok["status"]) == ["complete", "complete"] and (ok["error"] == "").all()
    assert list(bad["status"]) == ["failed", "failed"]
    assert all(e.startswith("CaseError: --set contact.tangential.friction=-1.0") for e in bad["error"]), list(bad["error"])
    # each complete variant wrote its own file, which records its settings as overrides
    assert all(pathlib_exists(p) for p in ok["output"])
    assert ok["largest_r_u"].notna().all()
    for _, row in ok.iterrows():
        with sandquake.results.open_result(row["output"], snapshots=False) as r:
            assert f"motion.amplitude={float(row['motion.amplitude'])}" in r.attrs["case_overrides"].splitlines()
    # the case file is run where it is: no copy of it is written
    assert not list(tmp_path.glob("*.toml"))


def pathlib_exists(p):
    import pathlib

    return pathlib.Path(p).exists()


def test_the_sweep_command(paper, tmp_path):
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-m", "sandquake", "sweep", str(paper / "case2.toml"), "--set", "motion.amplitude=9.0,18.0", "--until", "0.002", "--output-dir", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "motion.amplitude" in done.stdout and done.stdout.count("complete") == 2
    assert (tmp_path / "sweep.csv").exists() and (tmp_path / "variant_001.h5").exists()
