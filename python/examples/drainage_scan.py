"""Case 3's drainage regime: Table 3's drained permeabilities scaled by factors, and what the water does.

    python python/examples/drainage_scan.py [--factors 0.01 0.1 1 10 100 1000] [--until 0.2] [--out docs/figures]

For each factor f, `cases/paper/case3.toml` runs with its three permeabilities (k1, k2, k3) all
times f; above f = 1 with the implicit pore solver (the explicit update is unstable there at the
paper's dt). Case 1 (undrained) and case 2 (dry) run for reference. For each run it prints:

- the largest magnitude of a block's excess pressure (issue 3's check: case 3's must be under a
  tenth of case 1's),
- how much the lower blocks (1-4) breathe: the rms of each block's porosity about its 10 ms
  running mean, relative to the same in the dry case 2 (0: the water holds the blocks' volume,
  1: it lets them move as if dry),
- the median relative speed of touching grains (snapshots every 1 ms), relative to case 2's,
- the wall time of the run,

and plots the first three against f (`drainage_scan.png`). docs/model-notes.md ("Case 3: why the
drained case is not drained") reads the result.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile
import time

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

import numpy as np

import sandquake
from sandquake import results

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "cases" / "paper"


def variant(name: str, settings: dict | None = None) -> tuple[pathlib.Path, dict]:
    """Paper case `name` and the settings it runs with, as overrides ({dotted key: value}):
    `settings`, and a snapshot every 1 ms (for the contact speeds). The case file is not
    copied or edited: the core applies them (and the output file records them)."""
    return PAPER / f"{name}.toml", {"output.snapshot_interval": 0.001, **(settings or {})}


def high_passed(x: np.ndarray, n: int) -> np.ndarray:
    """x less its running mean over n samples; NaN within half a window of either end."""
    out = np.full(len(x), np.nan)
    mean = np.convolve(x, np.ones(n) / n, "valid")
    out[n // 2 : n // 2 + len(mean)] = x[n // 2 : n // 2 + len(mean)] - mean
    return out


def measure(case: pathlib.Path, overrides: dict, h5: pathlib.Path, until) -> dict:
    """Runs `case` with `overrides` into `h5` and measures it (the file is removed after)."""
    start = time.perf_counter()
    sandquake.run_case(case, h5, until=until, overrides=overrides)
    wall = time.perf_counter() - start
    m = measure_file(h5)
    h5.unlink()
    return {**m, "wall": wall}


def measure_file(h5: pathlib.Path) -> dict:
    """The measures of the run in `h5` (see the module doc), and its attributes."""
    with results.open_result(h5) as r:
        t = r.time
        n_window = max(int(round(0.01 / (t[1] - t[0]))), 1)
        after = t >= 0.03  # past the taper and the first period
        porosity = r.series["block_porosity"]
        swing = np.array([np.nanstd(high_passed(porosity[:, b], n_window)[after]) / porosity[after, b].mean() for b in range(6)])
        speeds = []
        for s in r.snapshots:
            if s.time < 0.03 or len(s.contact_i) == 0:
                continue
            speeds.append(np.median(np.linalg.norm(s.velocity[s.contact_i] - s.velocity[s.contact_j], axis=1)))
        largest = float(np.abs(r.series["block_excess_pore_pressure"]).max()) if r.saturated else 0.0
        attrs = dict(r.attrs)
    return {"largest": largest, "swing": swing, "speed": float(np.mean(speeds)), "attrs": attrs}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--factors", type=float, nargs="+", default=[0.01, 0.1, 1, 10, 100, 1000])
    ap.add_argument("--until", type=float, default=None, help="simulated time per run, s (default: the case's 0.2 s)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        dry = measure(*variant("case2"), tmp / "case2.h5", a.until)
        undrained = measure(*variant("case1"), tmp / "case1.h5", a.until)
        scan = []
        water = tomllib.loads((PAPER / "case3.toml").read_text())["water"]  # Table 3, case 3
        k1, k2, k3 = (water[k] for k in ("permeability_open", "permeability_contact", "permeability_frame"))
        for f in a.factors:
            case, overrides = variant(
                "case3",
                {
                    # k x f to four significant digits
                    "water.permeability_open": float(f"{k1 * f:.3e}"),
                    "water.permeability_contact": float(f"{k2 * f:.3e}"),
                    "water.permeability_frame": float(f"{k3 * f:.3e}"),
                    "water.pore_solver": "implicit" if f > 1 else "explicit",
                },
            )
            m = measure(case, overrides, tmp / f"case3_x{f:g}.h5", a.until)
            scan.append((f, m))
            print(f"factor {f:g} done ({m['wall']:.1f} s)", flush=True)

    def row(label, m):
        rel = m["swing"][:4] / dry["swing"][:4]
        return f"| {label} | {m['largest']:.3f} | {rel.min():.2f}-{rel.max():.2f} | {m['speed'] / dry['speed']:.2f} | {m['wall']:.1f} |"

    print("| run | largest block pressure, N/m | blocks 1-4 porosity swing / dry | contact speed / dry | wall, s |")
    print("|---|---|---|---|---|")
    print(row("case 1 (undrained)", undrained))
    for f, m in scan:
        print(row(f"case 3, permeabilities x {f:g}", m))
    print(row("case 2 (dry)", dry))
    print(f"issue 3's bound (a tenth of case 1's largest): {0.1 * undrained['largest']:.3f} N/m")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fs = np.array([f for f, _ in scan])
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    axes[0].loglog(fs, [m["largest"] for _, m in scan], "o-", label="case 3 scaled")
    axes[0].axhline(undrained["largest"], color="k", ls="--", label="case 1 (undrained)")
    axes[0].axhline(0.1 * undrained["largest"], color="r", ls=":", label="a tenth of case 1")
    axes[0].set_ylabel("largest |block pressure|, N/m")
    axes[1].semilogx(fs, [(m["swing"][:4] / dry["swing"][:4]).mean() for _, m in scan], "o-")
    axes[1].axhline((undrained["swing"][:4] / dry["swing"][:4]).mean(), color="k", ls="--")
    axes[1].set_ylabel("blocks 1-4 porosity swing / dry")
    axes[2].semilogx(fs, [m["speed"] / dry["speed"] for _, m in scan], "o-")
    axes[2].axhline(undrained["speed"] / dry["speed"], color="k", ls="--")
    axes[2].set_ylabel("contact relative speed / dry")
    for ax in axes:
        ax.axvline(1.0, color="0.6", lw=0.8)
        ax.set_xlabel("permeabilities / Table 3's case 3")
    axes[0].legend(fontsize=8)
    fig.suptitle("Case 3: how drained is the drained case (0.2 s of 1800 gal, 50 Hz)")
    fig.tight_layout()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "drainage_scan.png", dpi=110)
    print(f"wrote {out / 'drainage_scan.png'}")


if __name__ == "__main__":
    main()
