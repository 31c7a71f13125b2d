"""Read a sandquake HDF5 output file (docs/output.md) as plain numpy arrays and metadata."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import h5py
import numpy as np


@dataclass
class Snapshot:
    time: float
    position: np.ndarray  # (N, 2) m
    velocity: np.ndarray  # (N, 2) m/s
    angular_velocity: np.ndarray  # (N,) rad/s
    radius: np.ndarray  # (N,) m
    kind: np.ndarray  # (N,) uint8
    contact_i: np.ndarray
    contact_j: np.ndarray
    normal_force: np.ndarray  # (C,) N
    tangential_force: np.ndarray  # (C,) N
    pores: Optional[Dict[str, np.ndarray]] = None  # area, water, pressure, centroid, polygon_*


@dataclass
class Result:
    """Everything in one output file."""

    path: str
    attrs: Dict[str, object]
    series: Dict[str, np.ndarray]
    snapshots: List[Snapshot] = field(default_factory=list)
    #: The layers of the effective-stress series (`/layers`: z_bottom, z_top, depth,
    #: initial_sigma_v, surface_height), None for a run written without them.
    layers: Optional[Dict[str, object]] = None
    #: Rows and columns of the block grid of `block_porosity` and `block_excess_pore_pressure`
    #: (block b is row b // columns from the bottom, column b % columns from the left).
    blocks: Tuple[int, int] = (3, 2)

    @property
    def time(self) -> np.ndarray:
        return self.series["time"]

    @property
    def saturated(self) -> bool:
        return "block_excess_pore_pressure" in self.series


def _attr(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v


def open_result(path: str, snapshots: bool = True) -> Result:
    """Reads `path`; with snapshots=False only attributes and series."""
    with h5py.File(path, "r") as f:
        attrs = {k: _attr(v) for k, v in f.attrs.items()}
        series = {k: f["series"][k][()] for k in f["series"]}
        s_attrs = f["series"].attrs
        blocks = (int(s_attrs.get("block_rows", 3)), int(s_attrs.get("block_columns", 2)))
        layers = None
        if "layers" in f:
            layers = {k: f["layers"][k][()] for k in f["layers"]}
            layers.update({k: _attr(v) for k, v in f["layers"].attrs.items()})
        snaps = []
        if snapshots:
            for name in sorted(f["snapshots"]):
                g = f["snapshots"][name]
                pores = None
                if "pore_area" in g:
                    pores = {k[len("pore_"):]: g[k][()] for k in g if k.startswith("pore_")}
                snaps.append(
                    Snapshot(
                        time=float(g.attrs["time"]),
                        position=g["position"][()],
                        velocity=g["velocity"][()],
                        angular_velocity=g["angular_velocity"][()],
                        radius=g["radius"][()],
                        kind=g["kind"][()],
                        contact_i=g["contact_i"][()],
                        contact_j=g["contact_j"][()],
                        normal_force=g["normal_force"][()],
                        tangential_force=g["tangential_force"][()],
                        pores=pores,
                    )
                )
    return Result(path=str(path), attrs=attrs, series=series, snapshots=snaps, layers=layers, blocks=blocks)
