"""Runs the seven cases of the paper's Table 1 and writes their figures and docs/reproduction.md.

    python python/examples/reproduce_paper.py [--out docs/figures] [--until 0.2]

Each case runs with its case file's embedded settings (cases/paper/caseN.toml) through the same
code path as `sandquake run`; the figures are the paper's kinds (particles with velocities and
force chains, block pressure histories, porosity histories), and the page puts each beside what
the paper reports and says whether the run agrees (by the checks of tests/paper_*_cases.rs).
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

import sandquake
from sandquake import plot, results

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "cases" / "paper"

REPORTED = {
    1: "excess pressure = dynamic part at the input frequency + a DC part rising in blocks 1-4; DC near zero in 5-6; porosity falls a little (less than case 2)",
    2: "particles subside, packing densifies: porosity falls more than in case 1",
    3: "excess pressure almost zero in all blocks",
    4: "porosity almost unchanged; pressure fluctuates around zero, sometimes negative; no accumulation",
    5: "porosity almost unchanged",
    6: "pressure builds up as in case 1",
    7: "porosity falls as in case 2",
}


def last_quarter(r, blocks):
    t = r.time
    q = t >= 0.75 * t[-1]
    return float(r.series["block_excess_pore_pressure"][q][:, blocks].mean())


def first_quarter(r, blocks):
    t = r.time
    q = t <= 0.25 * t[-1]
    return float(r.series["block_excess_pore_pressure"][q][:, blocks].mean())


def porosity_change(r):
    p = r.series["porosity"]
    return float(p[-max(len(p) // 20, 1):].mean() - p[0])


def verdicts(runs):
    v = {}
    c = runs
    d2 = porosity_change(c[2])
    v[2] = (d2 < -1e-3, f"porosity change {d2:+.5f}")
    d5 = porosity_change(c[5])
    v[5] = (abs(d5) < abs(d2) / 3, f"porosity change {d5:+.5f} (case 2: {d2:+.5f})")
    d7 = porosity_change(c[7])
    v[7] = (d7 < -1e-3, f"porosity change {d7:+.5f}")
    lo1, hi1 = last_quarter(c[1], [0, 1, 2, 3]), last_quarter(c[1], [4, 5])
    d1 = porosity_change(c[1])
    v[1] = (lo1 > 0 and lo1 >= 3 * max(hi1, 0) and d1 > d2, f"last-quarter mean U: blocks 1-4 {lo1:+.3f}, blocks 5-6 {hi1:+.3f} N/m; porosity change {d1:+.5f}")
    m1 = np.abs(c[1].series["block_excess_pore_pressure"]).max()
    m3 = np.abs(c[3].series["block_excess_pore_pressure"]).max()
    v[3] = (m3 < 0.1 * m1, f"largest magnitude of a block U {m3:.3f} N/m (case 1: {m1:.3f})")
    lo4 = last_quarter(c[4], [0, 1, 2, 3])
    min4 = c[4].series["block_excess_pore_pressure"].min()
    d4 = porosity_change(c[4])
    rise1 = lo1 - first_quarter(c[1], [0, 1, 2, 3])
    rise4 = lo4 - first_quarter(c[4], [0, 1, 2, 3])
    v[4] = (
        lo1 > 0 and lo4 < lo1 / 5 and rise1 > 0 and rise4 < rise1 / 5 and min4 < 0 and abs(d4) < 1e-4,
        f"last-quarter blocks 1-4 {lo4:+.3f} N/m (case 1: {lo1:+.3f}), rise from the first quarter {rise4:+.4f} (case 1: {rise1:+.4f}), lowest {min4:+.3f}, porosity change {d4:+.6f}",
    )
    lo6, hi6 = last_quarter(c[6], [0, 1, 2, 3]), last_quarter(c[6], [4, 5])
    v[6] = (lo6 > 0 and lo6 > hi6, f"last-quarter mean U: blocks 1-4 {lo6:+.3f}, blocks 5-6 {hi6:+.3f} N/m")
    return v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    ap.add_argument("--until", type=float, default=None, help="simulated time per case, s (default: the case's)")
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = {}
    for n in range(1, 8):
        h5 = out / f"case{n}.h5"
        print(f"case {n} ...", flush=True)
        sandquake.run_case(str(PAPER / f"case{n}.toml"), str(h5), until=a.until)
        runs[n] = results.open_result(str(h5))
    figs = {}
    for n, r in runs.items():
        snap = r.snapshots[len(r.snapshots) // 2]
        f = plot.particles(snap, title=f"case {n}, t = {snap.time:.3f} s")
        figs[(n, "particles")] = f"case{n}_particles.png"
        f.savefig(out / figs[(n, "particles")], dpi=110)
        if r.saturated:
            f = plot.block_pressures(r, title=f"case {n}: excess pore pressure")
            figs[(n, "pressure")] = f"case{n}_pressure.png"
            f.savefig(out / figs[(n, "pressure")], dpi=110)
    for name, group in [("porosity_sine_hysteretic", [1, 2, 3]), ("porosity_sine_elastic", [4, 5]), ("porosity_el_centro", [6, 7])]:
        f = plot.porosity([(f"case {n}", runs[n]) for n in group])
        f.savefig(out / f"{name}.png", dpi=110)
    v = verdicts(runs)
    rel = lambda p: pathlib.Path("figures") / p  # noqa: E731
    lines = [
        "# Reproduction of the paper's Table 1",
        "",
        "Made by `python python/examples/reproduce_paper.py`; every case runs its case file with its embedded settings.",
        "Checks are those of `tests/paper_dry_cases.rs` and `tests/paper_saturated_cases.rs`; the saturated cases use",
        "the buoyancy of the shaken water (`accelerates_with_ground`), and why case 3's drained result is not reproduced",
        "with Table 3's permeabilities is in `docs/model-notes.md` (Saturated cases, \"Case 3: why the drained case is not drained\").",
        "Every case starts in equilibrium: its `[start]` section relaxes the settled packing under the case's own law (and",
        "buoyant weight) until the unbalanced force is below 1e-3 (1.2e-4 to 7.7e-4 at t = 0, against 0.4-0.5 as settled;",
        "`sandquake check` prints it). Before that start, case 2's porosity fell by 0.00306 and case 7's by 0.00283.",
        "",
        "| case | paper reports | sandquake | agrees |",
        "|---|---|---|---|",
    ]
    for n in range(1, 8):
        ok, text = v[n]
        lines.append(f"| {n} | {REPORTED[n]} | {text} | {'yes' if ok else '**no**'} |")
    lines += ["", "## Porosity (Figs. 15, 16, 20)", ""]
    for name in ["porosity_sine_hysteretic", "porosity_sine_elastic", "porosity_el_centro"]:
        lines.append(f"![{name}]({rel(name + '.png')})")
        lines.append("")
    for n in range(1, 8):
        lines += [f"## Case {n}", "", f"Paper: {REPORTED[n]}.", "", f"sandquake: {v[n][1]} ({'agrees' if v[n][0] else 'does not agree'}).", ""]
        lines.append(f"![case {n} particles]({rel(figs[(n, 'particles')])})")
        if (n, "pressure") in figs:
            lines.append(f"![case {n} pressure]({rel(figs[(n, 'pressure')])})")
        lines.append("")
    (ROOT / "docs" / "reproduction.md").write_text("\n".join(lines))
    for h5 in out.glob("*.h5"):
        h5.unlink()
    print("wrote docs/reproduction.md")


if __name__ == "__main__":
    main()
