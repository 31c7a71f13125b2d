"""Runs model grounds of cases/ground/ (or reads their output files) and draws what liquefies.

    python python/examples/ground_liquefaction.py [--cases small_loose_sine small_dense_sine]
        [--runs DIR] [--out docs/figures] [--threads 2] [--frequency 10] [--shaking 1.0]

Each case runs through the same code path as `sandquake run` into DIR/<case>.h5, unless that
file is already there (so a long run is done once, by this script or by `sandquake run`). For
each case it prints, per layer, the largest r_u (its running mean over one period of the sine,
so the cycle's swing does not count), when, and the coordination and effective stress there
then; the r_u at the end of shaking and at the end; and the settlement. It draws:

- `<case>_r_u.png`: r_u of every layer over time, and as a depth-time map;
- `<case>_profiles.png`: r_u and sigma'_v / sigma'_v0 against depth at five times;
- `<case>_pore_pressure.png`: the pores coloured by excess pressure at the start, at the largest
  r_u and at the end;
- `<case>_force_chains.png`: the same with the normal-force chains over them, on one width scale;
- `ground_settlement.png`: the settlement of every case;
- `ground_generation.png`: r_u of the layer that liquefies against N / N_L, beside Seed et al.
  (1975), for every case that reaches r_u = 0.95.

docs/liquefaction.md reads the numbers and shows the figures.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

import sandquake
from sandquake import plot, results

ROOT = pathlib.Path(__file__).resolve().parents[2]


def running_mean(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing running mean over `window` samples along axis 0 (the first window-1 samples
    average what there is)."""
    c = np.cumsum(np.concatenate([np.zeros((1,) + x.shape[1:]), x]), axis=0)
    n = np.minimum(np.arange(1, len(x) + 1), window)
    idx = np.arange(1, len(x) + 1)
    return (c[idx] - c[idx - n]) / n.reshape((-1,) + (1,) * (x.ndim - 1))


def summarise(name: str, r: results.Result, frequency: float, shaking: float) -> dict:
    t = r.time
    w = max(int(round(1.0 / frequency / (t[1] - t[0]))), 1)
    s = r.series
    r_u = running_mean(s["layer_r_u"], w)
    sigma_v = running_mean(s["layer_sigma_v"], w) / np.asarray(r.layers["initial_sigma_v"])
    depth = np.asarray(r.layers["depth"])
    k_end_shake = int(np.argmin(np.abs(t - shaking)))
    print(f"\n{name}: porosity at t = 0 {s['porosity'][0]:.4f}, unbalanced force at t = 0 {r.attrs.get('start_unbalanced_force', float('nan')):.2e}")
    print("  layer  depth(mm)  sigma'_v0(N/m)  porosity0  max r_u  at t(s)  coord then (t=0)  sigma'_v/sigma'_v0 then  r_u end-shaking  r_u end")
    best = (-1.0, 0, 0)
    for l in range(r_u.shape[1]):
        k = int(np.argmax(r_u[:, l]))
        if r_u[k, l] > best[0]:
            best = (r_u[k, l], l, k)
        sig = sigma_v[k, l]
        print(
            f"  {l:5d}  {depth[l] * 1e3:9.1f}  {r.layers['initial_sigma_v'][l]:14.3f}  {s['layer_porosity'][0, l]:9.3f}  {r_u[k, l]:7.3f}  {t[k]:7.3f}"
            f"  {s['layer_coordination'][k, l]:5.2f} ({s['layer_coordination'][0, l]:4.2f})  {sig:23.3f}  {r_u[k_end_shake, l]:15.3f}  {r_u[-1, l]:7.3f}"
        )
    h = s["surface_height"]
    print(f"  settlement: {(h[0] - h[k_end_shake]) * 1e3:.3f} mm at the end of shaking, {(h[0] - h[-1]) * 1e3:.3f} mm at the end; porosity {s['porosity'][-1]:.4f} at the end")
    if r.snapshots:
        # coordination of the whole ground counting every touching contact, and only those that
        # carry at least a tenth (a hundredth) of the start's mean contact force
        f0 = r.snapshots[0].normal_force
        f0 = f0[f0 > 0].mean()
        line = []
        for snap in r.snapshots:
            grains = (snap.role == 0).sum()
            ends = lambda m: ((snap.role[snap.contact_i[m]] == 0).sum() + (snap.role[snap.contact_j[m]] == 0).sum()) / grains  # noqa: E731
            fn = snap.normal_force
            line.append(f"{snap.time:.1f} s: {ends(fn > 0):.2f} / {ends(fn > 0.1 * f0):.2f} / {ends(fn > 0.01 * f0):.2f}")
        print("  coordination, all touching / carrying >= 0.1 / >= 0.01 of the start's mean force: " + "; ".join(line))
    print(f"  wall time {r.attrs.get('wall_time_s', float('nan')):.0f} s, {r.attrs.get('threads')} threads")
    return {"r_u_max": best[0], "layer": best[1], "k": best[2]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["small_loose_sine", "small_dense_sine"])
    ap.add_argument("--runs", default=str(ROOT / "target" / "ground-runs"), help="directory of the output files")
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--frequency", type=float, default=10.0, help="Hz: the shaking's, for the one-period running mean")
    ap.add_argument("--shaking", type=float, default=1.0, help="s: when the shaking ends")
    a = ap.parse_args()
    runs, out = pathlib.Path(a.runs), pathlib.Path(a.out)
    runs.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    loaded = []
    for name in a.cases:
        h5 = runs / f"{name}.h5"
        if not h5.exists():
            print(f"running {name} -> {h5}")
            sandquake.run_case(str(ROOT / "cases" / "ground" / f"{name}.toml"), str(h5), threads=a.threads)
        r = results.open_result(str(h5))
        loaded.append((name, r))
    generation = []
    for name, r in loaded:
        info = summarise(name, r, a.frequency, a.shaking)
        plot.layer_r_u(r, title=f"{name}: r_u by layer").savefig(out / f"{name}_r_u.png", dpi=110)
        plot.r_u_profiles(r, [0.0, 0.25, 0.5, 1.0, r.time[-1]], title=f"{name}: r_u and effective stress by depth").savefig(out / f"{name}_profiles.png", dpi=110)
        if r.snapshots and r.snapshots[0].pores is not None:
            t_best = r.time[info["k"]]
            snaps = [r.snapshots[0], min(r.snapshots, key=lambda s: abs(s.time - t_best)), r.snapshots[-1]]
            vmax = max(np.abs(s.pores["pressure"]).max() for s in snaps)
            fig = plot.Figure(figsize=(16, 4.2))
            for i, s in enumerate(snaps):
                plot.pore_pressure_field(s, ax=fig.add_subplot(1, 3, i + 1), vmax=vmax)
            fig.tight_layout()
            fig.savefig(out / f"{name}_pore_pressure.png", dpi=110)
            # the force chains over the pressures, one width scale for the three (the largest
            # contact force at the start: 3 points)
            scale = float(np.abs(snaps[0].normal_force).max())
            fig = plot.Figure(figsize=(16, 4.2))
            for i, (s, when) in enumerate(zip(snaps, ["before shaking", "at the largest r_u", "at the end"])):
                plot.pore_pressure_field(s, ax=fig.add_subplot(1, 3, i + 1), vmax=vmax, force_scale=scale, title=f"{when}: t = {s.time:.2f} s")
            fig.tight_layout()
            fig.savefig(out / f"{name}_force_chains.png", dpi=110)
        if info["r_u_max"] >= 0.95:
            generation.append((name, r, info["layer"], a.frequency, 0.0))
    plot.settlement(loaded).savefig(out / "ground_settlement.png", dpi=110)
    if generation:
        plot.generation_curve(generation).savefig(out / "ground_generation.png", dpi=110)


if __name__ == "__main__":
    main()
