#!/usr/bin/env python3
"""Runs every case in cases/ with two sandquake binaries and checks that their outputs are
bit-identical: every /series dataset, every dataset of the last snapshot, and the run's physics
attributes (steps, energy ledger, water balance; not wall times or the version string).

Usage: python scripts/compare_builds.py OLD_BINARY NEW_BINARY [--until T] [--steps N] [--out DIR]
       [--old-root DIR]

`--old-root DIR` runs the old binary on DIR/cases (the old tree's case files: a build whose
schema gained or lost a key reads its own files), the new one on this tree's; the cases are
matched by their path under cases/. A snapshot's `kind` (builds before the role rename) is
compared with the new build's `role`.

A case runs for min(its duration, --until, --steps x its dt): the default keeps the whole
comparison at a few minutes on 2 cores while every case crosses several pore and neighbour
rebuilds. A case the binaries refuse must be refused by both, with the same message. Needs h5py
and numpy. Exit status 1 when some case differs.
"""
import argparse
import pathlib
import subprocess
import sys

import h5py
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
# attributes that describe the physics (not wall times, threads, or the version)
PHYSICS_ATTRS = [
    "status", "error", "dt", "dt_limit", "dt_binding_limit", "steps", "time", "max_overlap_ratio",
    "neighbor_rebuilds", "work_input", "dissipated_energy", "energy_residual",
    "energy_residual_relative", "pore_rebuilds", "water_balance_residual", "rebuild_water_exchange",
    "darcy_dissipation", "pore_gap_work", "rebuild_water_energy", "pore_solver_iterations",
    "pore_solver_unconverged", "motion",
]


def cases():
    for f in sorted((ROOT / "cases").rglob("*.toml")):
        # packing files, prototypes (sandquake scale's inputs, not cases), and the large grounds
        # (first line "# check: parse-only"), whose packings take minutes to settle
        if f.name.startswith("packing") or f.parent.name == "prototypes" or f.read_text().startswith("# check: parse-only"):
            continue
        # element tests (cases/element/) have no ground-case counterpart in older builds; their
        # own tests compare them (tests/element_cases.rs)
        if f.parent.name == "element":
            continue
        yield f


def dt_of(binary, case):
    r = subprocess.run([binary, "check", str(case)], capture_output=True, text=True)
    for line in r.stdout.splitlines():
        if line.strip().startswith("dt "):
            return float(line.split()[1])
    return None


def run(binary, case, until, out):
    args = [binary, "run", str(case), "-q", "-o", str(out), "--threads", "2"]
    if until is not None:
        args += ["--until", repr(until)]
    return subprocess.run(args, capture_output=True, text=True)


#: Whether a series only the new build writes counts as no difference (`--allow-new-series`).
args_new_series_ok = False


def differences(a_path, b_path):
    diffs = []
    with h5py.File(a_path, "r") as a, h5py.File(b_path, "r") as b:
        for name in PHYSICS_ATTRS:
            va, vb = a.attrs.get(name), b.attrs.get(name)
            if not np.array_equal(np.asarray(va), np.asarray(vb)):
                diffs.append(f"attribute {name}: {va!r} != {vb!r}")
        sa, sb = a["series"], b["series"]
        for name in sorted(set(sa) | set(sb)):
            if name in sb and name not in sa and args_new_series_ok:
                continue  # a series the new build adds (the old one's are all compared)
            if name not in sa or name not in sb:
                diffs.append(f"series/{name} only in one file")
            elif not np.array_equal(sa[name][()], sb[name][()]):
                d = np.nanmax(np.abs(sa[name][()] - sb[name][()])) if sa[name].shape == sb[name].shape else "shape"
                diffs.append(f"series/{name} differs (max |diff| {d})")
        last_a = max(a["snapshots"], key=int)
        last_b = max(b["snapshots"], key=int)
        ga, gb = a["snapshots"][last_a], b["snapshots"][last_b]
        if last_a != last_b:
            diffs.append(f"last snapshot {last_a} != {last_b}")
        renamed = {"kind": "role"}  # the old name of a dataset -> the new
        names_a = {renamed.get(n, n): n for n in ga}
        for name in sorted(set(names_a) | set(gb)):
            if name not in names_a or name not in gb:
                diffs.append(f"snapshot/{name} only in one file")
            elif not np.array_equal(ga[names_a[name]][()], gb[name][()]):
                diffs.append(f"snapshot/{name} differs")
    return diffs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--until", type=float, default=None, help="cap on each run's simulated time, s")
    ap.add_argument("--steps", type=int, default=100_000, help="cap on each run's steps")
    ap.add_argument("--out", default="/tmp/sandquake-compare")
    ap.add_argument("--reuse-old", action="store_true", help="keep the old binary's outputs from an earlier call")
    ap.add_argument("--old-root", default=None, help="the old tree, whose cases/ the old binary runs (default: this tree's)")
    ap.add_argument("--allow-new-series", action="store_true", help="a series only the new build writes is not a difference (the old build's are all compared)")
    args = ap.parse_args()
    global args_new_series_ok
    args_new_series_ok = args.allow_new_series
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    failed = 0
    for case in cases():
        name = f"{case.parent.name}-{case.stem}"
        old_case = pathlib.Path(args.old_root) / case.relative_to(ROOT) if args.old_root else case
        # (a case the old build refuses runs on the new one for as long as the others)
        dt = dt_of(args.old, old_case) or dt_of(args.new, case)
        until = None
        if dt is not None:
            caps = [c for c in (args.until, args.steps * dt) if c is not None]
            until = min(caps) if caps else None
        old = out / f"{name}.old.h5"
        if args.reuse_old and (old.exists() or (out / f"{name}.old.refused").exists()):
            refused = out / f"{name}.old.refused"
            ra = subprocess.CompletedProcess([], 1 if refused.exists() else 0, "", refused.read_text() if refused.exists() else "")
            if refused.exists():
                ra.returncode = int(ra.stderr.split("\n", 1)[0])
                ra.stderr = ra.stderr.split("\n", 1)[1]
        else:
            ra = run(args.old, old_case, until, old)
            if ra.returncode != 0:
                (out / f"{name}.old.refused").write_text(f"{ra.returncode}\n{ra.stderr}")
        rb = run(args.new, case, until, out / f"{name}.new.h5")
        if ra.returncode != 0 or rb.returncode != 0:
            same = ra.returncode == rb.returncode and ra.stderr.strip().splitlines()[-1:] == rb.stderr.strip().splitlines()[-1:]
            if ra.returncode != 0 and (rb.returncode == 0 or not same):
                failed += 1
                print(f"DIFFERS {name}: exit {ra.returncode} vs {rb.returncode}\n  old: {ra.stderr.strip()[-300:]}\n  new: {rb.stderr.strip()[-300:]}")
                continue
            if ra.returncode != 0:
                print(f"same    {name}: refused by both ({ra.stderr.strip().splitlines()[-1][:100]})")
                continue
        diffs = differences(out / f"{name}.old.h5", out / f"{name}.new.h5")
        if diffs:
            failed += 1
            print(f"DIFFERS {name}:\n  " + "\n  ".join(diffs))
        else:
            print(f"same    {name} (until {until} s)")
    print(f"{failed} case(s) differ")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
