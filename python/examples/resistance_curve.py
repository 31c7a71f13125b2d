"""A liquefaction-resistance curve: the cycles to liquefaction N_L of a model ground against the
amplitude of a sine shaking.

    python python/examples/resistance_curve.py [--case cases/ground/small_loose_sine.toml]
        [--amplitudes 1.5 2.25 3.0 4.5] [--cycles 20] [--runs DIR] [--out docs/figures]
        [--sandquake target/release/sandquake] [--threads 1]

For each amplitude (m/s^2) it writes a variant of the case that shakes at that amplitude for
`--cycles` cycles of the case's frequency and then stops (no rest: only the cycles count), runs
it with the `sandquake` binary into DIR/amplitude_<a>.h5 (unless that file is there already),
and finds N_L: the cycles until the one-period running mean of some layer's r_u first reaches
0.95 (`plot.cycles_to_liquefaction`). It prints the table and draws
`<case>_resistance.png` (N_L against amplitude) and `<case>_resistance_generation.png` (each
run's r_u against N / N_L beside Seed et al. 1975).

On this 2-core machine one 2,000-grain run of 20 cycles at 10 Hz takes about 15 minutes on one
thread.
"""

from __future__ import annotations

import argparse
import pathlib
import re
import subprocess
import sys
import tomllib

import numpy as np

from sandquake import plot, results

ROOT = pathlib.Path(__file__).resolve().parents[2]


def variant(case: pathlib.Path, amplitude: float, cycles: float, out: pathlib.Path) -> pathlib.Path:
    """A copy of `case` shaking at `amplitude` for `cycles` cycles, its packing path made
    absolute; only the lines of those keys change, so every comment stays."""
    text = case.read_text()
    parsed = tomllib.loads(text)
    m = parsed["motion"]
    if m.get("type") != "sine":
        sys.exit(f"{case}: [motion] must be a sine for a resistance curve, got {m.get('type')!r}")
    shaking = cycles / m["frequency"]
    start = m.get("start", 0.0)

    def set_key(section: str, key: str, value: str, text: str) -> str:
        head = text.index(f"[{section}]")
        nxt = text.find("\n[", head + 1)
        body = text[head: nxt if nxt >= 0 else len(text)]
        new, n = re.subn(rf"(?m)^{key}\s*=\s*[^#\n]*?(\s*#|$)", rf"{key} = {value}\1", body, count=1)
        if n != 1:
            sys.exit(f"{case}: no `{key}` in [{section}]")
        return text[:head] + new + text[head + len(body):]

    text = set_key("motion", "amplitude", repr(amplitude), text)
    text = set_key("motion", "duration", repr(shaking), text)
    text = set_key("simulation", "duration", repr(start + shaking), text)
    packing = (case.parent / parsed["packing"]["file"]).resolve()
    text = set_key("packing", "file", f'"{packing}"', text)
    path = out / f"amplitude_{amplitude:g}.toml"
    path.write_text(f"# {case.name} at {amplitude:g} m/s^2 for {cycles:g} cycles (written by resistance_curve.py)\n" + text)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=str(ROOT / "cases" / "ground" / "small_loose_sine.toml"))
    ap.add_argument("--amplitudes", nargs="+", type=float, default=[1.5, 2.25, 3.0, 4.5], help="m/s^2")
    ap.add_argument("--cycles", type=float, default=20.0, help="cycles of shaking in every run")
    ap.add_argument("--runs", default=str(ROOT / "target" / "resistance-runs"))
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    ap.add_argument("--sandquake", default=str(ROOT / "target" / "release" / "sandquake"))
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    case = pathlib.Path(a.case).resolve()
    runs, out = pathlib.Path(a.runs), pathlib.Path(a.out)
    runs.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    motion = tomllib.loads(case.read_text())["motion"]
    frequency, start = motion["frequency"], motion.get("start", 0.0)
    rows, generation = [], []
    for amplitude in a.amplitudes:
        h5 = runs / f"amplitude_{amplitude:g}.h5"
        if not h5.exists():
            toml = variant(case, amplitude, a.cycles, runs)
            print(f"running {toml.name} -> {h5}", flush=True)
            subprocess.run([a.sandquake, "run", str(toml), "-o", str(h5), "--threads", str(a.threads)], check=True)
        r = results.open_result(str(h5))
        found = [(plot.cycles_to_liquefaction(r, l, frequency, start)[0], l) for l in range(r.series["layer_r_u"].shape[1])]
        n_l, layer = min(found, key=lambda x: x[0] if np.isfinite(x[0]) else np.inf)
        peak = max(plot.cycles_to_liquefaction(r, l, frequency, start)[2].max() for l in range(len(found)))
        rows.append((amplitude, n_l))
        depth = r.layers["depth"][layer] * 1e3
        print(f"  {amplitude:5.2f} m/s^2 ({amplitude / 9.81:.3f} g): N_L = {n_l:5.1f} (layer {layer}, {depth:.0f} mm deep); largest one-period r_u {peak:.3f}; wall {r.attrs.get('wall_time_s', float('nan')):.0f} s")
        if np.isfinite(n_l):
            generation.append((f"{amplitude:g} m/s^2", r, layer, frequency, start))
    name = case.stem
    plot.resistance_curve(rows, a.cycles, title=f"{name}: cycles to r_u = 0.95").savefig(out / f"{name}_resistance.png", dpi=110)
    if generation:
        plot.generation_curve(generation, title=f"{name}: pore-pressure generation by amplitude").savefig(out / f"{name}_resistance_generation.png", dpi=110)


if __name__ == "__main__":
    main()
