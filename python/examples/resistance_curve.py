"""A liquefaction-resistance curve: the cycles to liquefaction N_L of a model ground against the
amplitude of a sine shaking.

    python python/examples/resistance_curve.py [--case cases/ground/small_loose_sine.toml]
        [--amplitudes 1.5 2.25 3.0 4.5] [--cycles 20] [--runs DIR] [--out docs/figures]
        [--sandquake target/release/sandquake] [--threads 1]

For each amplitude (m/s^2) it runs the case shaking at that amplitude for `--cycles` cycles of
the case's frequency and then stopping (no rest: only the cycles count): the `sandquake` binary
with those settings as `--set KEY=VALUE` (the case file is not copied or edited; the output
file records them), into DIR/amplitude_<a>.h5 unless that file is there already. It finds, for
each of `--levels` (0.95 and 0.8 by default), the cycles until the one-period running mean of
some layer's r_u first reaches it (`plot.cycles_to_liquefaction`; N_L at 0.95), and the plateau
(the largest such mean). It prints the table and draws
`<case>_resistance.png` (cycles against amplitude, a line per level) and
`<case>_resistance_generation.png` (each run's r_u against N / N_L beside Seed et al. 1975, for
the runs that reach the first level).

On this 2-core machine one 2,000-grain run of 20 cycles at 10 Hz takes about 15 minutes on one
thread.
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

import numpy as np
import tomli_w

from sandquake import plot, results

ROOT = pathlib.Path(__file__).resolve().parents[2]


def variant(case: pathlib.Path, amplitude: float, cycles: float) -> dict:
    """The settings ({dotted key: value}) that make `case` shake at `amplitude` m/s^2 for
    `cycles` cycles of its sine and end with the shaking."""
    m = tomllib.loads(case.read_text())["motion"]
    if m.get("type") != "sine":
        sys.exit(f"{case}: [motion] must be a sine for a resistance curve, got {m.get('type')!r}")
    shaking = cycles / m["frequency"]
    start = m.get("start", 0.0)
    return {"motion.amplitude": float(amplitude), "motion.duration": float(shaking), "simulation.duration": float(start + shaking)}


def command(sandquake: str, case: pathlib.Path, h5: pathlib.Path, threads: int, settings: dict) -> list:
    """The `sandquake run` command line of `case` into `h5` with `settings` as `--set KEY=VALUE`
    (the value as TOML, written by tomli-w)."""
    sets = []
    for key, value in settings.items():
        sets += ["--set", f"{key}={tomli_w.dumps({'v': value}).partition(' = ')[2].strip()}"]
    return [sandquake, "run", str(case), "-o", str(h5), "--threads", str(threads), *sets]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "cases" / "ground" / "small_loose_sine.toml"))
    ap.add_argument("--amplitudes", nargs="+", type=float, default=[1.5, 2.25, 3.0, 4.5], help="m/s^2")
    ap.add_argument("--cycles", type=float, default=20.0, help="cycles of shaking in every run")
    ap.add_argument("--runs", default=str(ROOT / "target" / "resistance-runs"))
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    ap.add_argument("--sandquake", default=str(ROOT / "target" / "release" / "sandquake"))
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--levels", nargs="+", type=float, default=[0.95, 0.8], help="r_u levels to count cycles to (0.95: liquefaction; the others show where a plateau below it lies)")
    a = ap.parse_args()
    case = pathlib.Path(a.case).resolve()
    runs, out = pathlib.Path(a.runs), pathlib.Path(a.out)
    runs.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    motion = tomllib.loads(case.read_text())["motion"]
    frequency, start = motion["frequency"], motion.get("start", 0.0)
    rows = {level: [] for level in a.levels}
    generation = []
    print(f"levels of the one-period mean r_u: {a.levels}; plateau: the largest one-period mean of any layer")
    for amplitude in a.amplitudes:
        h5 = runs / f"amplitude_{amplitude:g}.h5"
        if not h5.exists():
            print(f"running {case.name} at {amplitude:g} m/s^2 -> {h5}", flush=True)
            subprocess.run(command(a.sandquake, case, h5, a.threads, variant(case, amplitude, a.cycles)), check=True)
        r = results.open_result(str(h5), snapshots=False)
        layers = range(r.series["layer_r_u"].shape[1])
        plateau = max(plot.cycles_to_liquefaction(r, l, frequency, start)[2].max() for l in layers)
        line = [f"  {amplitude:5.2f} m/s^2 ({amplitude / 9.81:.3f} g): plateau r_u {plateau:.3f}"]
        for level in a.levels:
            found = [(plot.cycles_to_liquefaction(r, l, frequency, start, level)[0], l) for l in layers]
            n, layer = min(found, key=lambda x: x[0] if np.isfinite(x[0]) else np.inf)
            rows[level].append((amplitude, n))
            line.append(f"N to {level:g}: {n:5.1f}" + (f" (layer {layer}, {r.layers['depth'][layer] * 1e3:.0f} mm deep)" if np.isfinite(n) else ""))
            if level == a.levels[0] and np.isfinite(n):
                generation.append((f"{amplitude:g} m/s^2", r, layer, frequency, start))
        line.append(f"wall {r.attrs.get('wall_time_s', float('nan')):.0f} s")
        print("; ".join(line))
    name = case.stem
    curves = {f"r_u = {level:g}": rows[level] for level in a.levels}
    plot.resistance_curve(curves, a.cycles, title=f"{name}: cycles to a one-period mean r_u").savefig(out / f"{name}_resistance.png", dpi=110)
    if generation:
        plot.generation_curve(generation, title=f"{name}: pore-pressure generation by amplitude").savefig(out / f"{name}_resistance_generation.png", dpi=110)


if __name__ == "__main__":
    main()
