"""The paper's kinds of figure, from a result file (`sandquake.results`) or a live Simulation.

- `particles`: particles with velocity arrows and normal-force chains (Figs. 5, 8, 10, 13, 19);
- `block_pressures`: excess pore-pressure histories of the six blocks (Figs. 11, 14, 17, 18);
- `porosity`: porosity histories of one or more runs (Figs. 15, 16, 20);
- `layer_r_u`: the pore-pressure ratio r_u of each layer over time, and as a depth-time map;
- `r_u_profiles`: r_u and the effective stress against depth at chosen times;
- `settlement`: the surface settlement of one or more runs;
- `pore_pressure_field`: a snapshot's pores coloured by excess pressure, with the grains (and
  the force chains);
- `generation_curve`: r_u of a layer against the number of cycles over those to liquefaction,
  beside Seed et al. (1975)'s curve (`cycles_to_liquefaction` counts them);
- `resistance_curve`: cycles to liquefaction against the shaking's amplitude;
- `seepage_profile`, `consolidation`, `undrained_porosity`: the pore-water verification figures,
  from the CSVs `tests/verification.rs` writes.

Every function draws into a new `matplotlib.figure.Figure` (or the given axes) and returns it:
no pyplot, so importing this module switches no backend, opens no window and registers no
figure; a figure is freed when it is dropped. `fig.savefig(...)` writes it.

matplotlib is the package's optional `plot` extra (``pip install 'sandquake[plot]'``): without
it, importing this module raises an ImportError that says so; the rest of the package works.
"""

from __future__ import annotations

from typing import Iterable, Optional, Tuple, Union

import numpy as np

try:
    import matplotlib
    from matplotlib.figure import Figure
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle
except ImportError as e:  # the optional extra is not installed
    raise ImportError("sandquake.plot needs matplotlib: pip install 'sandquake[plot]' (or ./python[plot])", name=e.name, path=e.path) from e

from .results import Result, Snapshot


def _subplots(*grid, figsize, **kw):
    """A new matplotlib Figure (no pyplot: no global state, no backend switched; it is freed
    when dropped) and its axes, as `pyplot.subplots` gives them."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*grid, **kw)


def _finish(fig, ax, xlabel: str, ylabel: str, title: str, legend_size: int = 8):
    """Labels, legend and title of a one-axes figure, laid out; returns the figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=legend_size)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def _state(source) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """(position, velocity, radius, role, contact_i, contact_j, normal_force, time) of a
    snapshot or a live Simulation."""
    if isinstance(source, Snapshot):
        s = source
        return s.position, s.velocity, s.radius, s.role, s.contact_i, s.contact_j, s.normal_force, s.time
    c = source.contacts()
    return source.positions, source.velocities, source.radii, source.roles, c["i"], c["j"], c["normal_force"], source.time


def _force_chains(ax, pos_mm: np.ndarray, ci: np.ndarray, cj: np.ndarray, fn: np.ndarray, force_scale: Optional[float], color=None) -> None:
    """Normal-force chains: a line between the centres of each contact, 3 points wide at
    `force_scale` (N; the largest force when None), red in compression, blue in tension (or all
    `color`)."""
    if not len(fn):
        return
    scale = force_scale if force_scale is not None else max(np.abs(fn).max(), 1e-300)
    segs = np.stack([pos_mm[ci], pos_mm[cj]], axis=1)
    colors = color if color is not None else np.where(fn >= 0, "tab:red", "tab:blue")
    ax.add_collection(LineCollection(segs, linewidths=np.minimum(3.0 * np.abs(fn) / scale, 6.0), colors=colors))


def particles(source, ax=None, arrows: bool = True, forces: bool = True, arrow_scale: Optional[float] = None, title: Optional[str] = None, force_scale: Optional[float] = None):
    """Particles of a snapshot (or a live Simulation): grains grey, frame dark; velocity
    arrows (grains); normal-force chains as lines between centres, width proportional to force
    (3 points at `force_scale` N, the largest force when None: give one scale to compare
    snapshots)."""
    pos, vel, rad, role, ci, cj, fn, t = _state(source)
    fig = ax.figure if ax is not None else Figure(figsize=(6, 6))
    ax = ax if ax is not None else fig.add_subplot(111)
    pos_mm = pos * 1e3
    circles = [Circle((x, z), r * 1e3) for (x, z), r in zip(pos_mm, rad)]
    colors = np.where(role == 0, "0.8", "0.35")
    ax.add_collection(PatchCollection(circles, facecolors=colors, edgecolors="0.5", linewidths=0.3))
    if forces:
        _force_chains(ax, pos_mm, ci, cj, fn, force_scale)
    if arrows:
        g = role == 0
        ax.quiver(pos_mm[g, 0], pos_mm[g, 1], vel[g, 0], vel[g, 1], color="tab:green", scale=arrow_scale, width=0.003)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(title if title is not None else f"t = {t:.3f} s")
    return fig


def block_pressures(result: Result, title: Optional[str] = None, ylim=None):
    """Excess pore pressure histories of the blocks, laid out as they sit in the ground (the
    paper's six: two columns, three rows, 5-6 on top)."""
    if not result.saturated:
        raise ValueError(f"{result.path}: a dry run has no pore pressures")
    t = result.time
    u = result.series["block_excess_pore_pressure"]
    rows, cols = result.blocks
    fig, axes = _subplots(rows, cols, figsize=(4 * cols, 2.3 * rows + 0.1), sharex=True, sharey=True, squeeze=False)
    for b in range(rows * cols):
        row, col = rows - 1 - b // cols, b % cols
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
    axes[0, -1].legend(fontsize=7, loc="upper right")
    fig.suptitle(title if title is not None else "excess pore pressure")
    fig.tight_layout()
    return fig


def _per_run(results: Iterable[Tuple[str, Result]], value, ylabel: str, title: str):
    """One line per run (label, result) of `value(result)` against time."""
    fig, ax = _subplots(figsize=(7, 4))
    for label, r in results:
        ax.plot(r.time, value(r), label=label, lw=1.0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    return fig


def porosity(results: Iterable[Tuple[str, Result]], title: Optional[str] = None):
    """Porosity histories of several runs, one line each (label, result)."""
    return _per_run(results, lambda r: r.series["porosity"], "porosity", title if title is not None else "porosity of the internal assembly")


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
    fig, ax = _subplots(figsize=(6, 4.5))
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


def _layers(result: Result):
    if result.layers is None or "layer_r_u" not in result.series:
        raise ValueError(f"{result.path}: no layer pore-pressure series (a dry run, or output.layers = 0)")
    return result.layers


def layer_r_u(result: Result, title: Optional[str] = None):
    """r_u = excess pore pressure / initial vertical effective stress of every layer over time
    (left, a line per layer coloured by depth) and as a depth-time map (right)."""
    lay = _layers(result)
    t, r_u, depth = result.time, result.series["layer_r_u"], np.asarray(lay["depth"])
    fig, (a, b) = _subplots(1, 2, figsize=(11, 4))
    cmap = matplotlib.colormaps["viridis"]
    for l in range(r_u.shape[1]):
        a.plot(t, r_u[:, l], lw=0.8, color=cmap(l / max(r_u.shape[1] - 1, 1)), label=f"{depth[l] * 1e3:.0f} mm")
    a.axhline(1.0, color="0.4", lw=0.6, ls="--")
    a.set_xlabel("t (s)")
    a.set_ylabel("r_u")
    a.legend(title="depth", fontsize=7)
    edges = np.concatenate([[lay["surface_height"] - lay["z_bottom"][0]], lay["surface_height"] - np.asarray(lay["z_top"])]) * 1e3
    dt = t[1] - t[0] if t.size > 1 else 1.0
    m = b.pcolormesh(np.append(t, t[-1] + dt), edges, r_u.T, cmap="magma", vmin=0.0, vmax=1.0)
    b.invert_yaxis()
    b.set_xlabel("t (s)")
    b.set_ylabel("depth (mm)")
    fig.colorbar(m, ax=b, label="r_u")
    fig.suptitle(title if title is not None else "pore-pressure ratio by depth")
    fig.tight_layout()
    return fig


def r_u_profiles(result: Result, times: Iterable[float], title: Optional[str] = None):
    """r_u (left) and sigma'_v / sigma'_v0 (right) against depth, at each of `times` (s)."""
    lay = _layers(result)
    t, depth = result.time, np.asarray(lay["depth"]) * 1e3
    fig, (a, b) = _subplots(1, 2, figsize=(9, 4.5), sharey=True)
    for when in times:
        k = int(np.argmin(np.abs(t - when)))
        a.plot(result.series["layer_r_u"][k], depth, marker="o", label=f"t = {t[k]:.2f} s")
        b.plot(result.series["layer_sigma_v"][k] / np.asarray(lay["initial_sigma_v"]), depth, marker="o")
    a.invert_yaxis()
    a.axvline(1.0, color="0.4", lw=0.6, ls="--")
    a.set_xlabel("r_u")
    a.set_ylabel("depth (mm)")
    a.legend(fontsize=7)
    b.axvline(0.0, color="0.4", lw=0.6)
    b.set_xlabel("sigma'_v / sigma'_v0")
    fig.suptitle(title if title is not None else "pore-pressure ratio and effective stress against depth")
    fig.tight_layout()
    return fig


def settlement(results: Iterable[Tuple[str, Result]], title: Optional[str] = None):
    """Settlement of the free surface (its height at t = 0 less now, mm) of several runs."""
    return _per_run(
        results,
        lambda r: (r.series["surface_height"][0] - r.series["surface_height"]) * 1e3,
        "settlement (mm)",
        title if title is not None else "surface settlement",
    )


def pore_pressure_field(snapshot: Snapshot, ax=None, vmax: Optional[float] = None, title: Optional[str] = None, force_scale: Optional[float] = None):
    """A snapshot's pores as polygons coloured by excess pressure (N/m), the grains outlined. (A
    pore of several boundary loops, a rare merged shape, is drawn as one polygon through them.)
    With `force_scale` (N) the normal-force chains are drawn over them in black, 3 points wide at
    that force (give one scale to compare snapshots)."""
    from matplotlib.collections import PolyCollection

    if snapshot.pores is None:
        raise ValueError("the snapshot has no pores (a dry run)")
    fig = ax.figure if ax is not None else Figure(figsize=(10, 4))
    ax = ax if ax is not None else fig.add_subplot(111)
    pos_mm = snapshot.position * 1e3
    verts, offsets = snapshot.pores["polygon_vertices"], snapshot.pores["polygon_offsets"]
    polys = [pos_mm[verts[offsets[k]:offsets[k + 1]]] for k in range(len(offsets) - 1)]
    u = snapshot.pores["pressure"]
    lim = vmax if vmax is not None else max(np.abs(u).max(), 1e-300)
    pc = PolyCollection(polys, array=u, cmap="coolwarm", edgecolors="none")
    pc.set_clim(-lim, lim)
    ax.add_collection(pc)
    circles = [Circle((x, z), r * 1e3) for (x, z), r in zip(pos_mm, snapshot.radius)]
    ax.add_collection(PatchCollection(circles, facecolors="none", edgecolors="0.3", linewidths=0.2))
    if force_scale is not None:
        _force_chains(ax, pos_mm, snapshot.contact_i, snapshot.contact_j, snapshot.normal_force, force_scale, color="k")
    fig.colorbar(pc, ax=ax, label="excess pore pressure (N/m)")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(title if title is not None else f"t = {snapshot.time:.2f} s")
    return fig


def seed_curve(cycle_ratio: np.ndarray, alpha: float = 0.7) -> np.ndarray:
    """Seed et al. (1975): r_u = 1/2 + (1/pi) asin(2 (N/N_L)^(1/alpha) - 1), for N/N_L in [0, 1]."""
    x = np.clip(np.asarray(cycle_ratio, dtype=float), 0.0, 1.0)
    return 0.5 + np.arcsin(2.0 * x ** (1.0 / alpha) - 1.0) / np.pi


def cycles_to_liquefaction(result: Result, layer: int, frequency: float, start: float = 0.0, level: float = 0.95):
    """N_L, the number of cycles of a shaking at `frequency` (Hz, from `start`, s) until the
    running mean of `layer`'s r_u over one period first reaches `level` (NaN if it never does),
    and that running mean with its times (centred on each window): (N_L, times, mean)."""
    t = result.time
    w = max(int(round(1.0 / frequency / (t[1] - t[0]))), 1)
    mean = np.convolve(result.series["layer_r_u"][:, layer], np.ones(w) / w, mode="valid")
    tm = t[w - 1:] - 0.5 / frequency
    reached = np.nonzero((mean >= level) & (tm > start))[0]
    n_l = (tm[reached[0]] - start) * frequency if len(reached) else float("nan")
    return n_l, tm, mean


def generation_curve(runs: Iterable[Tuple[str, Result, int, float, float]], title: Optional[str] = None):
    """r_u of a layer against the number of cycles N over N_L, those to r_u = 0.95, beside Seed
    et al. (1975)'s curve. Each run is (label, result, layer, frequency Hz, shaking start s); r_u
    is taken as its running mean over one period, so the cycle's own swing does not count."""
    fig, ax = _subplots(figsize=(6, 4.5))
    x = np.linspace(0.0, 1.0, 201)
    ax.plot(x, seed_curve(x), color="k", lw=1.5, label="Seed et al. (1975), alpha = 0.7")
    for label, r, layer, frequency, start in runs:
        n_l, tm, mean = cycles_to_liquefaction(r, layer, frequency, start)
        if not np.isfinite(n_l):
            continue  # never reached, or only before the shaking started: no cycles to count
        keep = (tm >= start) & (tm <= start + n_l / frequency)
        ax.plot((tm[keep] - start) * frequency / n_l, mean[keep], lw=1.0, label=f"{label} (N_L = {n_l:.1f})")
    ax.set_xlabel("N / N_L")
    ax.set_ylabel("r_u")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7)
    ax.set_title(title if title is not None else "pore-pressure generation")
    fig.tight_layout()
    return fig


def resistance_curve(curves, shaken_cycles: float, title: Optional[str] = None):
    """Cycles to liquefaction against the shaking's amplitude (a liquefaction-resistance
    curve), one line per criterion: `curves` maps a label (say "r_u = 0.95") to rows of
    (amplitude in m/s^2, cycles N or NaN when the criterion was not met within
    `shaken_cycles`); those are drawn as arrows at `shaken_cycles`, pointing right."""
    fig, ax = _subplots(figsize=(6, 4.5))
    for i, (label, rows) in enumerate(curves.items()):
        rows = sorted(rows)
        a = np.array([r[0] for r in rows]) / 9.81
        n = np.array([r[1] for r in rows], dtype=float)
        ok = np.isfinite(n)
        ax.plot(n[ok], a[ok], "o-", color=f"C{i}", label=f"{label}: reached")
        if (~ok).any():
            ax.plot(np.full((~ok).sum(), shaken_cycles), a[~ok], ">", color=f"C{i}", ms=9, alpha=0.6, label=f"{label}: not in {shaken_cycles:g} cycles")
    ax.set_xscale("log")
    return _finish(fig, ax, "cycles N", "amplitude (g)", title if title is not None else "liquefaction resistance")


def _verification_csv(path: str):
    """A CSV of tests/verification.rs: its comment line (units, measured values) and its
    columns by name."""
    import csv

    with open(path) as f:
        comment = f.readline().lstrip("# ").strip()
        rows = list(csv.DictReader(f))
    return comment, {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def seepage_profile(paths: Iterable[Tuple[str, str]], title: Optional[str] = None):
    """Steady seepage through grounds (tests/verification.rs writes target/verification/
    seepage_<case>.csv): each pore's steady excess pressure against its height, with the
    area-weighted mean over horizontal bins, for each (label, csv path)."""
    fig, ax = _subplots(figsize=(6, 4.5))
    for i, (label, path) in enumerate(paths):
        comment, c = _verification_csv(path)
        h, u, a = c["height"], c["pressure"], c["area"]
        ax.plot(u, h * 1e3, ".", ms=1.5, color=f"C{i}", alpha=0.3)
        edges = np.linspace(0.0, h.max(), 16)
        k = np.clip(np.digitize(h, edges) - 1, 0, len(edges) - 2)
        mean = np.array([np.average(u[k == b], weights=a[k == b]) if (k == b).any() else np.nan for b in range(len(edges) - 1)])
        coeff = comment.split("Darcy coefficient ")[1].split(" ")[0]
        ax.plot(mean, 0.5 * (edges[1:] + edges[:-1]) * 1e3, "o-", color=f"C{i}", label=f"{label}: k = {float(coeff):.2e} m^3/(N s)")
    return _finish(fig, ax, "steady excess pressure (N/m), floor held at 1", "height above the floor (mm)", title if title is not None else "steady seepage: Darcy's straight line")


def consolidation(path: str, title: Optional[str] = None):
    """A rigid ground draining through its surface against Terzaghi's series (tests/
    verification.rs writes target/verification/consolidation_<case>.csv): the network's excess
    pressure by depth (points, row means) and the series (lines, continuous), at each time
    factor T = c t / H^2."""
    comment, c = _verification_csv(path)
    fig, ax = _subplots(figsize=(6, 4.5))
    z = np.linspace(0.0, 1.0, 201)
    for i, tv in enumerate(np.unique(c["time_factor"])):
        sel = c["time_factor"] == tv
        m = np.pi * (2 * np.arange(400) + 1) / 2.0
        series = (2.0 / m[None, :] * np.sin(m[None, :] * z[:, None]) * np.exp(-(m ** 2)[None, :] * tv)).sum(axis=1)
        ax.plot(series, z, color=f"C{i}", lw=1.0)
        ax.plot(c["network"][sel], c["depth_fraction"][sel], "o", color=f"C{i}", label=f"T = {tv:.2f}")
    ax.invert_yaxis()
    ax.set_xlabel("U / U0")
    ax.set_ylabel("depth below the surface / H")
    ax.legend(fontsize=8, title="network (points), Terzaghi (lines)", title_fontsize=7)
    ax.set_title(title if title is not None else "consolidation of a rigid ground")
    fig.tight_layout()
    return fig


def undrained_porosity(path: str, title: Optional[str] = None):
    """A sealed ground against the same ground dry under the same shaking (tests/
    verification.rs writes target/verification/undrained_cyclic.csv): the interior porosity's
    change of each, and the sealed pores' area strain."""
    comment, c = _verification_csv(path)
    fig, ax = _subplots(figsize=(6, 4.5))
    ax.plot(c["time"], c["dry"] - c["dry"][0], "o-", label="dry: porosity change")
    ax.plot(c["time"], c["sealed"] - c["sealed"][0], "s-", label="sealed: porosity change")
    ax.plot(c["time"], c["pore_area_strain"], "^-", label="sealed: pore-area strain")
    ax.axhline(0.0, color="0.5", lw=0.6)
    return _finish(fig, ax, "t (s)", "change from t = 0", title if title is not None else "undrained cyclic shaking")


def reconsolidation(result: Result, start: float, cv: float, mv: float, storage: float, title: Optional[str] = None, window: float = 0.005, fitted_cv: Optional[float] = None):
    """A shaken ground at rest beside Terzaghi (sandquake.consolidation): each layer's excess
    pressure from `start` (s) on, measured (lines; means over `window` s) and Terzaghi's from
    the measured profile at `start` with the consolidation coefficient `cv` (m^2/s, dashed);
    and the surface's settlement since `start`, measured and Terzaghi's with the skeleton's
    compressibility `mv` (m/N); the water that leaves is the settlement plus the water's own
    expansion, `storage` (the network's S, m/N) times the pressure lost. With `fitted_cv`, Terzaghi's layers at that c_v too (dotted)."""
    from .consolidation import settlement as terzaghi_settlement
    from .consolidation import terzaghi_layers
    from .results import layer_edges, settlement_by_water, window_mean

    lay = _layers(result)
    t = result.time
    u = np.asarray(result.series["layer_excess_pore_pressure"])[:, ::-1]  # top first
    edges = layer_edges(result)
    u0 = window_mean(result, u, start, window)
    rest = t >= start
    predicted = terzaghi_layers(u0, edges, cv, t[rest] - start)
    fitted = terzaghi_layers(u0, edges, fitted_cv, t[rest] - start) if fitted_cv else None
    fig, (a, b) = _subplots(1, 2, figsize=(11, 4))
    depth_mid = 0.5 * (edges[:-1] + edges[1:])
    cmap = matplotlib.colormaps["viridis"]
    for l in range(u.shape[1]):
        c = cmap(l / max(u.shape[1] - 1, 1))
        a.plot(t[rest], u[rest, l], color=c, lw=0.8, label=f"{depth_mid[l] * 1e3:.0f} mm")
        a.plot(t[rest], predicted[:, l], color=c, lw=1.2, ls="--")
        if fitted is not None:
            a.plot(t[rest], fitted[:, l], color=c, lw=1.0, ls=":")
    a.set_xlabel("t (s)")
    a.set_ylabel("excess pore pressure (N/m)")
    a.legend(title="depth (measured; Terzaghi dashed" + (f", at c_v {fitted_cv:.3g} dotted)" if fitted_cv else ")"), fontsize=7, title_fontsize=7)
    b.plot(t[rest], settlement_by_water(result, start, storage, window) * 1e3, color="C0", lw=0.8, label="measured (water out / width, less the water's own expansion)")
    b.plot(t[rest], terzaghi_settlement(u0, edges, cv, mv, t[rest] - start) * 1e3, color="C1", ls="--", label=f"Terzaghi, m_v {mv:.3g} m/N")
    b.set_xlabel("t (s)")
    b.set_ylabel("settlement since the start of the rest (mm)")
    b.legend(fontsize=8)
    fig.suptitle(title if title is not None else f"reconsolidation from t = {start:.4g} s, c_v = {cv:.3g} m^2/s ({lay['depth'].size} layers)")
    fig.tight_layout()
    return fig
