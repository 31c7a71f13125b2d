"""The paper's kinds of figure, from a result file (`sandquake.results`) or a live Simulation.

- `particles`: particles with velocity arrows and normal-force chains (Figs. 5, 8, 10, 13, 19);
- `block_pressures`: excess pore-pressure histories of the six blocks (Figs. 11, 14, 17, 18);
- `porosity`: porosity histories of one or more runs (Figs. 15, 16, 20).

Every function draws into a new figure (or the given axes) and returns the figure; it never
opens a window (the Agg backend works without a display).
"""

from __future__ import annotations

from typing import Iterable, Optional, Tuple, Union

import matplotlib

matplotlib.use("Agg", force=False)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from .results import Result, Snapshot  # noqa: E402


def _state(source) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """(position, velocity, radius, kind, contact_i, contact_j, normal_force, time)."""
    if isinstance(source, Snapshot):
        s = source
        return s.position, s.velocity, s.radius, s.kind, s.contact_i, s.contact_j, s.normal_force, s.time
    c = source.contacts()
    return source.positions, source.velocities, source.radii, source.kinds, c["i"], c["j"], c["normal_force"], source.time


def particles(source, ax=None, arrows: bool = True, forces: bool = True, arrow_scale: Optional[float] = None, title: Optional[str] = None):
    """Particles of a snapshot (or a live Simulation): grains grey, frame dark; velocity
    arrows (grains); normal-force chains as lines between centres, width proportional to force."""
    pos, vel, rad, kind, ci, cj, fn, t = _state(source)
    fig = ax.figure if ax is not None else plt.figure(figsize=(6, 6))
    ax = ax if ax is not None else fig.add_subplot(111)
    pos_mm = pos * 1e3
    circles = [Circle((x, z), r * 1e3) for (x, z), r in zip(pos_mm, rad)]
    colors = np.where(kind == 0, "0.8", "0.35")
    ax.add_collection(PatchCollection(circles, facecolors=colors, edgecolors="0.5", linewidths=0.3))
    if forces and len(fn):
        segs = np.stack([pos_mm[ci], pos_mm[cj]], axis=1)
        w = 3.0 * np.abs(fn) / max(np.abs(fn).max(), 1e-300)
        ax.add_collection(LineCollection(segs, linewidths=w, colors=np.where(fn >= 0, "tab:red", "tab:blue")))
    if arrows:
        g = kind == 0
        ax.quiver(pos_mm[g, 0], pos_mm[g, 1], vel[g, 0], vel[g, 1], color="tab:green", scale=arrow_scale, width=0.003)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(title if title is not None else f"t = {t:.3f} s")
    return fig


def block_pressures(result: Result, title: Optional[str] = None, ylim=None):
    """Excess pore pressure histories of blocks 1-6 (two columns, three rows: 5-6 on top)."""
    if not result.saturated:
        raise ValueError(f"{result.path}: a dry run has no pore pressures")
    t = result.time
    u = result.series["block_excess_pore_pressure"]
    fig, axes = plt.subplots(3, 2, figsize=(8, 7), sharex=True, sharey=True)
    for b in range(6):
        row, col = 2 - b // 2, b % 2
        ax = axes[row, col]
        ax.plot(t, u[:, b], lw=0.6, color="tab:blue")
        w = max(int(round(0.02 / (t[1] - t[0]))), 1)
        if len(t) > w:
            ax.plot(t[w - 1:], np.convolve(u[:, b], np.ones(w) / w, mode="valid"), lw=1.5, color="tab:red", label="running mean (one period)")
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_title(f"block {b + 1}", fontsize=9)
        if ylim is not None:
            ax.set_ylim(*ylim)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("U (N/m)")
    axes[0, 1].legend(fontsize=7, loc="upper right")
    fig.suptitle(title if title is not None else "excess pore pressure")
    fig.tight_layout()
    return fig


def porosity(results: Iterable[Tuple[str, Result]], title: Optional[str] = None):
    """Porosity histories of several runs, one line each (label, result)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, r in results:
        ax.plot(r.time, r.series["porosity"], label=label, lw=1.0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("porosity")
    ax.legend()
    ax.set_title(title if title is not None else "porosity of the internal assembly")
    fig.tight_layout()
    return fig


def error_vs_runtime(csv_path: str, error: str = "position_error_over_mean_radius", title: Optional[str] = None):
    """Error against wall time, log-log, one line per knob (and per integrator for dt), from the
    CSV `sandquake convergence` writes."""
    import csv

    rows = list(csv.DictReader(open(csv_path)))
    groups: dict = {}
    for r in rows:
        if r["knob"] == "reference" or r.get("status", "ok") != "ok":
            continue  # the reference has no error; a refused or blown-up variant has none either
        key = r["knob"] if r["knob"] != "dt" else r["variant"].split(" ")[0]
        groups.setdefault(key, []).append((float(r["wall_time_s"]), float(r[error]), r["variant"]))
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for key, pts in groups.items():
        pts.sort()
        xs, ys = [p[0] for p in pts], [max(p[1], 1e-300) for p in pts]
        ax.loglog(xs, ys, "o-", label=key)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel(error.replace("_", " "))
    ax.legend(fontsize=8)
    ax.set_title(title if title is not None else "error against run time")
    fig.tight_layout()
    return fig
