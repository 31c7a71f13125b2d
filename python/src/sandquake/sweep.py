"""Parameter sweeps on dask.distributed: every combination of a grid of case settings, each run
as its own task on a Dask cluster (a LocalCluster by default; any `distributed.Client`, so a
cluster works unchanged), one HDF5 file per variant, and a table of what came out.

    import sandquake
    table = sandquake.sweep("cases/ground/small_loose_sine.toml",
                            grid={"motion.amplitude": [1.5, 3.0], "water.permeability_open": [1e3, 3e4]},
                            output_dir="sweep", until=0.5)

Keys are the case file's dotted key paths (`section.key`, `contact.normal.stiffness`). A
variant that fails (a refused value, a blow-up) is a row with its error, not the end of the
sweep. Needs `dask[distributed]` and `pandas` (`pip install "dask[distributed]" pandas`).
"""

from __future__ import annotations

import itertools
import json
import pathlib
import re
import time
from typing import Any, Dict, Mapping, Optional, Sequence

import numpy as np


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    raise TypeError(f"sweep value {v!r}: allowed are numbers, strings and booleans")


def with_setting(text: str, key: str, value: Any) -> str:
    """Case text with the dotted `key` (`section.key`, `contact.normal.stiffness`) set to
    `value`: its line replaced in its table, the comment kept; added at the table's end if the
    table does not set it yet. Raises KeyError for a table the case does not have."""
    section, _, name = key.rpartition(".")
    if not section:
        raise KeyError(f"{key!r}: give the key with its table, e.g. 'motion.amplitude'")
    head = re.search(rf"(?m)^\[{re.escape(section)}\][^\n]*\n", text)
    if head is None:
        raise KeyError(f"{key!r}: the case has no [{section}] table")
    nxt = re.search(r"(?m)^\[", text[head.end():])
    end = head.end() + (nxt.start() if nxt else len(text) - head.end())
    body = text[head.end():end]
    new, n = re.subn(rf"(?m)^{re.escape(name)}\s*=\s*[^#\n]*?(\s*#[^\n]*)?$", lambda m: f"{name} = {_toml_value(value)}" + (m.group(1) or ""), body, count=1)
    if n == 0:
        new = body.rstrip("\n") + f"\n{name} = {_toml_value(value)}\n\n"
    return text[: head.end()] + new + text[end:]


def _toml():
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        import tomli as tomllib
    return tomllib


def _summarise(row: Dict[str, Any], out: pathlib.Path) -> None:
    """The output file's status and summary figures into `row`."""
    from sandquake import results

    with results.open_result(str(out), snapshots=False) as r:
        s = r.series
        row["status"] = r.attrs.get("status", "")
        row["largest_r_u"] = float(np.nanmax(s["layer_r_u"])) if "layer_r_u" in s else float("nan")
        row["porosity_change"] = float(s["porosity"][-1] - s["porosity"][0])


def _run_variant(case_text: str, base_dir: str, output: str, until: Optional[float], settings: Dict[str, Any]) -> Dict[str, Any]:
    """One variant, on a worker: writes its case beside its output, runs it, and summarises.
    A blown-up or interrupted run keeps its file and its summary, with the error."""
    import sandquake

    row: Dict[str, Any] = dict(settings)
    out = pathlib.Path(output)
    case = out.with_suffix(".toml")
    text = case_text
    t0 = time.perf_counter()
    try:
        # the files the case names stay its own: their paths made absolute
        parsed = _toml().loads(text)
        for key, rel in [("packing.file", parsed.get("packing", {}).get("file")), ("motion.file", parsed.get("motion", {}).get("file"))]:
            if rel is not None:
                text = with_setting(text, key, str((pathlib.Path(base_dir) / rel).resolve()))
        for key, value in settings.items():
            text = with_setting(text, key, value)
        case.write_text(text)
        try:
            sandquake.run_case(str(case), str(out), until=until)
            row["error"] = ""
        except (sandquake.BlowUpError, sandquake.RunInterrupted) as e:
            row["error"] = f"{type(e).__name__}: {e}"
        _summarise(row, out)
    except Exception as e:  # a failed variant is a row, not the end of the sweep
        row["status"] = "failed"
        row["largest_r_u"] = float("nan")
        row["porosity_change"] = float("nan")
        row["error"] = f"{type(e).__name__}: {e}"
    row["wall_time_s"] = time.perf_counter() - t0
    row["output"] = str(out)
    return row


def variants(grid: Mapping[str, Sequence[Any]]):
    """Every combination of the grid's values, as dicts {key: value}, in the grid's order."""
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]


def sweep(case: str, grid: Mapping[str, Sequence[Any]], client=None, output_dir: str = ".", until: Optional[float] = None):
    """Runs every combination of `grid` ({dotted key: [values]}) of the case file `case` on a
    Dask client (a LocalCluster of processes when None), each into
    `output_dir/variant_NNN.h5`; returns a pandas DataFrame, a row per variant: its settings,
    status (`complete`, `blown_up`, `interrupted` or `failed`), largest_r_u (the largest r_u of
    any layer and sample; NaN dry), porosity_change, wall_time_s, output and error."""
    import pandas as pd
    from distributed import Client, LocalCluster

    case_path = pathlib.Path(case).resolve()
    text = case_path.read_text()
    for key in grid:
        with_setting(text, key, 0)  # a key whose table is missing fails here, before any work
    out = pathlib.Path(output_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    own = client is None
    if own:
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True)
        client = Client(cluster)
    try:
        futures = [
            client.submit(_run_variant, text, str(case_path.parent), str(out / f"variant_{k:03d}.h5"), until, v, pure=False)
            for k, v in enumerate(variants(grid))
        ]
        rows = client.gather(futures)
    finally:
        if own:
            client.close()
            cluster.close()
    return pd.DataFrame(rows)
