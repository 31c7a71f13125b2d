"""Parameter sweeps on dask.distributed: every combination of a grid of case settings, each run
as its own task on a Dask cluster (a LocalCluster by default; any `distributed.Client`, so a
cluster works unchanged), one HDF5 file per variant, and a table of what came out.

    import sandquake
    table = sandquake.sweep("cases/ground/small_loose_sine.toml",
                            grid={"motion.amplitude": [1.5, 3.0], "water.permeability_open": [1e3, 3e4]},
                            output_dir="sweep", until=0.5)

Keys are the case file's dotted key paths (`section.key`, `contact.normal.stiffness`). Each
variant's settings go to the core as overrides, as `sandquake run CASE --set KEY=VALUE` gives
them: the case file is not copied or edited, its relative paths stay its own, and a key it
does not set yet is added to its table. A variant that fails (a refused value, a blow-up) is a
row with its error, not the end of the sweep. Needs `dask[distributed]` and `pandas`
(`pip install "dask[distributed]" pandas`).
"""

from __future__ import annotations

import itertools
import os
import pathlib
import time
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _toml


def _overrides(settings: Mapping[str, Any]) -> List[Tuple[str, str]]:
    """A variant's settings as overrides for the core; a key without its table, or a value TOML
    cannot hold, is refused here (KeyError, TypeError)."""
    for key in settings:
        if not isinstance(key, str) or "." not in key.strip("."):
            raise KeyError(f"{key!r}: give the key with its table, e.g. 'motion.amplitude'")
    return _toml.overrides(settings)


def _summarise(row: Dict[str, Any], out: pathlib.Path) -> None:
    """The output file's status and summary figures into `row`."""
    from sandquake import results

    with results.open_result(str(out), snapshots=False) as r:
        s = r.series
        row["status"] = r.attrs.get("status", "")
        row["largest_r_u"] = float(np.nanmax(s["layer_r_u"])) if "layer_r_u" in s else float("nan")
        row["porosity_change"] = float(s["porosity"][-1] - s["porosity"][0])


def _run_variant(case: str, output: str, until: Optional[float], settings: Dict[str, Any]) -> Dict[str, Any]:
    """One variant, on a worker: runs the case file with its settings as overrides (the output
    file records them, and the case text as run) and summarises the output. A blown-up or
    interrupted run keeps its file and its summary, with the error."""
    import sandquake

    row: Dict[str, Any] = dict(settings)
    out = pathlib.Path(output)
    t0 = time.perf_counter()
    try:
        try:
            sandquake.run_case(case, out, until=until, overrides=settings)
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


def sweep(
    case: Union[str, "os.PathLike[str]"],
    grid: Mapping[str, Sequence[Any]],
    client=None,
    output_dir: Union[str, "os.PathLike[str]"] = ".",
    until: Optional[float] = None,
):
    """Runs every combination of `grid` ({dotted key: [values]}) of the case file `case` on a
    Dask client (a LocalCluster of processes when None), each into
    `output_dir/variant_NNN.h5` as `sandquake run CASE --set KEY=VALUE ...` would (the file
    records the settings and the case text as run); returns a pandas DataFrame, a row per
    variant: its settings, status (`complete`, `blown_up`, `interrupted` or `failed`),
    largest_r_u (the largest r_u of any layer and sample; NaN dry), porosity_change,
    wall_time_s (s), output and error (empty, or the exception, e.g. the CaseError naming
    ``--set KEY=VALUE`` for a value the schema refuses).

    A key without its table, a value TOML cannot hold (KeyError, TypeError) or a case file that
    is not there (FileNotFoundError) is refused before any work."""
    import pandas as pd
    from distributed import Client, LocalCluster

    case_path = pathlib.Path(case).resolve()
    if not case_path.is_file():
        raise FileNotFoundError(f"{case_path}: no such case file")
    every = variants(grid)
    for v in every:
        _overrides(v)  # refused here, before any work
    out = pathlib.Path(output_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    own = client is None
    if own:
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True)
        client = Client(cluster)
    try:
        futures = [
            client.submit(_run_variant, str(case_path), str(out / f"variant_{k:03d}.h5"), until, v, pure=False)
            for k, v in enumerate(every)
        ]
        rows = client.gather(futures)
    finally:
        if own:
            client.close()
            cluster.close()
    return pd.DataFrame(rows)
