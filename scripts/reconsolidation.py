#!/usr/bin/env python3
"""A shaken ground's reconsolidation at rest beside Terzaghi's solution (docs/real-sand.md,
"Reconsolidation"), from a run's output file and its case.

    sandquake run cases/ground/small_loose_sine_reconsolidating.toml --threads 2 -o recon.h5
    .venv/bin/python scripts/reconsolidation.py cases/ground/small_loose_sine_reconsolidating.toml recon.h5 \
        [--figures docs/figures] [--csv docs/real-sand/reconsolidation.csv] [--set KEY=VALUE ...]

What it measures:
- the start of the rest: the time after the shaking ends at which the layers' mean excess
  pressure is largest (the ground goes on generating pressure for a moment as it settles);
- the layers' excess pressure u0 there (5 ms means), the initial profile Terzaghi starts from;
- the skeleton's compressibility in the same ground, over the rest: m_v = the settlement over
  the effective stress the layers gained, int (u0 - u_end) dzeta (a secant, m/N in 2D); the
  settlement is the water out through the surface over the width, less the water's own
  expansion S int (u0 - u_end) dzeta;
- the network's Darcy coefficient D and storage S by the steady seepage solve, on the state at
  the end of the run (its last checkpoint) and at t = 0;
- c_v = D / (S + m_v), and Terzaghi's layers and settlement from u0 with it;
- the single c_v that fits the measured layers best (least squares over the rest), to say how
  much of the difference is the time scale and how much the shape;
- the volumetric strain after liquefaction, settlement / H, beside Ishihara and Yoshimine's
  (1992) chart in Yoshimine et al.'s (2006) fit at the ground's Dr.
"""

import argparse
import math
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import element_runs  # noqa: E402
import sandquake  # noqa: E402
from sandquake import results  # noqa: E402
from sandquake._toml import tomllib  # noqa: E402
from sandquake.consolidation import settlement, terzaghi_layers  # noqa: E402

#: The periodic cell's void-ratio limits of these grains (docs/element-tests.md): e_min, e_max.
E_MIN, E_MAX = 0.189, 0.217


def yoshimine_2006(dr: float, gamma_max: float = 0.08) -> float:
    """Post-liquefaction volumetric strain, Yoshimine, Nishizaki, Amano & Hosono (2006), Soil
    Dyn. Earthq. Eng. 26, their fit to Ishihara & Yoshimine's (1992) chart:
    eps_v = 1.5 exp(-2.5 Dr) min(0.08, gamma_max); gamma_max 0.08 is the chart's bound for a
    liquefied sand."""
    return 1.5 * math.exp(-2.5 * dr) * min(0.08, gamma_max)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case")
    ap.add_argument("output")
    ap.add_argument("--figures", default=None, help="a directory for the figures (sandquake.plot)")
    ap.add_argument("--csv", default=None, help="a CSV of the layers' measured and Terzaghi pressures")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="the run's --set settings (for the seepage at t = 0)")
    a = ap.parse_args()
    from sandquake._toml import read_value

    overrides = {k: read_value(v) for k, _, v in (item.partition("=") for item in a.set)}
    case = tomllib.loads(pathlib.Path(a.case).read_text())
    r = results.open_result(a.output)
    t = r.time
    u = np.asarray(r.series["layer_excess_pore_pressure"])[:, ::-1]  # top first
    edges = results.layer_edges(r)
    thickness = np.diff(edges)
    depth = edges[-1]
    motion = case["motion"]
    end_of_shaking = motion.get("start", 0.0) + motion["duration"]

    def at(series, when):
        return results.window_mean(r, series, when)

    after = (t >= end_of_shaking) & (t <= end_of_shaking + 0.2)
    mean_u = (u * thickness[None, :]).sum(axis=1) / depth
    start = float(t[after][np.argmax(mean_u[after])])
    u0 = at(u, start)
    u_end = at(u, t[-1] - 0.0025)
    # the network's D and S: at the end (the rest's state) and at t = 0
    first = sandquake.Simulation.from_case(a.case, overrides=overrides).seepage()
    try:
        end_state = sandquake.Simulation.load(a.output).seepage()
    except sandquake.CheckpointError as e:
        print(f"the run's end state cannot be loaded ({e}): D and S of the state at t = 0")
        end_state = first
    d, s = end_state["darcy_coefficient"], end_state["storage"]

    # the settlement by the water out (results.settlement_by_water), its final 5 ms mean; the
    # free surface's height and the layers' porosity beside it (both move with the surface
    # grains' arrangement, and the layers stay at their heights of t = 0 while the surface sinks
    # through the top one)
    width = results.region_width(r)
    gained = float(((u0 - u_end) * thickness).sum())
    rest = t >= start
    by_water = results.settlement_by_water(r, start, s)
    settled = float(by_water[t[rest] >= t[-1] - 0.005].mean())
    total = float(results.settlement_by_water(r, 0.0, s)[t >= t[-1] - 0.005].mean())
    surface = np.asarray(r.series["surface_height"])
    s_start, s_end = at(surface, start), at(surface, t[-1] - 0.0025)
    n_l = np.asarray(r.series["layer_porosity"])[:, ::-1]
    by_porosity = float(((at(n_l, start) - at(n_l, t[-1] - 0.0025)) / (1.0 - at(n_l, t[-1] - 0.0025)) * thickness).sum())
    mv = settled / gained

    cv = d / (s + mv)
    tr = t[rest] - start
    predicted = terzaghi_layers(u0, edges, cv, tr)
    scale = u0.max()
    rms = float(np.sqrt(np.mean((predicted - u[rest]) ** 2)) / scale)
    # the best single c_v: a scan in log c_v, then refined
    def misfit(c):
        return float(np.sqrt(np.mean((terzaghi_layers(u0, edges, c, tr, terms=400) - u[rest]) ** 2)) / scale)

    grid = np.geomspace(cv / 100, cv * 100, 81)
    best = grid[int(np.argmin([misfit(c) for c in grid]))]
    fine = np.geomspace(best / 1.2, best * 1.2, 41)
    best = fine[int(np.argmin([misfit(c) for c in fine]))]

    def half_time(series):
        m = (series * thickness[None, :]).sum(axis=1) / depth
        below = np.nonzero(m <= 0.5 * m[0])[0]
        return float(tr[below[0]]) if below.size else float("nan")

    porosity0 = float(np.asarray(r.series["porosity"])[0])
    e0 = porosity0 / (1.0 - porosity0)
    dr = (E_MAX - e0) / (E_MAX - E_MIN)
    print(f"start of the rest        {start:.4f} s (largest mean excess pressure after the shaking ends at {end_of_shaking} s)")
    print(f"u0, top first (N/m)      {np.array2string(u0, precision=4)}")
    print(f"u at the end (N/m)       {np.array2string(u_end, precision=4)}")
    print(f"settlement over the rest {settled * 1e6:.2f} um by the water out (width {width * 1e3:.2f} mm); the free surface's {(s_start - s_end) * 1e6:.2f} um, the layers' porosity's {by_porosity * 1e6:.2f} um; since t = 0 {total * 1e6:.2f} um by the water out")
    print(f"m_v (secant, the rest)   {mv:.4e} m/N   against the water's storage S {s:.4e} m/N ({mv / s:.1f} S)")
    print(f"D (seepage), end / t = 0 {d:.4e} / {first['darcy_coefficient']:.4e} m^3/(N s); S {s:.4e} / {first['storage']:.4e} m/N")
    print(f"c_v = D / (S + m_v)      {cv:.4e} m^2/s: Terzaghi's T = 1 at {depth**2 / cv:.4f} s (H {depth:.4e} m)")
    print(f"Terzaghi against measured: RMS {rms:.3f} of the largest u0; mean pressure halved at {half_time(predicted):.4f} s (Terzaghi) and {half_time(u[rest]):.4f} s (measured) after the start")
    print(f"best single c_v          {best:.4e} m^2/s ({best / cv:.2f} of D / (S + m_v)): RMS {misfit(best):.3f}")
    print(f"Terzaghi's settlement    {settlement(u0, edges, cv, mv, [tr[-1]])[0] * 1e6:.2f} um at the end; at the measured half time {settlement(u0, edges, cv, mv, [half_time(u[rest])])[0] * 1e6:.2f} um against {1e6 * float(by_water[np.abs(tr - half_time(u[rest])) <= 0.0025].mean()):.2f} um measured")
    print(f"volumetric strain        {settled / depth:.4%} over the rest, {total / depth:.4%} since t = 0; Dr {dr:.2f} (n {porosity0:.4f}, e {e0:.4f}; e_min {E_MIN}, e_max {E_MAX})")
    if 0.0 <= dr <= 1.0:
        print(f"Ishihara-Yoshimine       {yoshimine_2006(dr):.2%} at Dr {dr:.2f} (Yoshimine et al. 2006's fit, gamma_max >= 8 %)")
    else:
        print(f"Ishihara-Yoshimine       not applied: Dr {dr:.2f} by the cell's limits is outside 0-1; the fit gives {yoshimine_2006(0.0):.1%} at Dr 0")
    print(f"the model's whole range  {(E_MAX - E_MIN) / (1.0 + E_MAX):.2%} volumetric strain from e_max to e_min")
    if a.csv:
        rows = []
        for k in range(0, len(tr), max(1, len(tr) // 200)):
            for l in range(len(u0)):
                rows.append({"t_s": float(t[rest][k]), "depth_m": 0.5 * (edges[l] + edges[l + 1]), "measured_N_per_m": float(u[rest][k, l]), "terzaghi_N_per_m": float(predicted[k, l])})
        element_runs.write_csv(a.csv, rows)
    if a.figures:
        from sandquake import plot

        out = pathlib.Path(a.figures)
        out.mkdir(parents=True, exist_ok=True)
        name = pathlib.Path(a.case).stem
        plot.reconsolidation(r, start, cv, mv, s, fitted_cv=best).savefig(out / f"{name}_terzaghi.png", dpi=120)
        plot.layer_r_u(r).savefig(out / f"{name}_r_u.png", dpi=120)
        plot.r_u_profiles(r, [end_of_shaking, start, start + 0.1, start + 0.3, t[-1]]).savefig(out / f"{name}_profiles.png", dpi=120)
        print(f"figures in {out}")


if __name__ == "__main__":
    main()
