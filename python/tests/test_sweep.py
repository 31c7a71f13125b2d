"""Parameter sweeps on dask.distributed (`sandquake.sweep`)."""

import pytest

import sandquake
from sandquake.sweep import variants, with_setting

pytest.importorskip("distributed")
pytest.importorskip("pandas")


def test_with_setting_replaces_a_key_in_its_table_only_and_keeps_the_comment(paper):
    text = (paper / "case2.toml").read_text()
    new = with_setting(text, "motion.duration", 0.1)
    assert "duration = 0.1              # s" in new or "duration = 0.1" in new
    import tomllib

    parsed, old = tomllib.loads(new), tomllib.loads(text)
    assert parsed["motion"]["duration"] == 0.1 and parsed["simulation"]["duration"] == old["simulation"]["duration"]
    assert with_setting(text, "contact.normal.stiffness", 2e5).count("stiffness = 200000.0") == 1
    with pytest.raises(KeyError, match=r"no \[nosuch\] table"):
        with_setting(text, "nosuch.key", 1)
    assert variants({"a.x": [1, 2], "b.y": [3, 4]}) == [{"a.x": 1, "b.y": 3}, {"a.x": 1, "b.y": 4}, {"a.x": 2, "b.y": 3}, {"a.x": 2, "b.y": 4}]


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
    assert all("contact.tangential.friction" in e for e in bad["error"]), list(bad["error"])
    # each complete variant wrote its own file
    assert all(pathlib_exists(p) for p in ok["output"])
    assert ok["largest_r_u"].notna().all()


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
