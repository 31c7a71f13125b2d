#!/usr/bin/env python3
"""The laminar-box ground against the element test: does the box add something the element
does not have?

From a ground run (cases/ground/small_loose_sine.toml by default; its output, or run here on one
thread, about 15 minutes): per layer, sigma'_v0, the porosity, the cyclic stress ratio the
shaking put on it (from its own shear-stress series `series/layer_shear`: the mean over the first
`--cycles` cycles of each cycle's largest |tau - its mean|, over sigma'_v0; and Seed & Idriss's
equivalent 0.65 max |tau| / sigma'_v0), and the cycles to r_u 0.7, 0.8 and 0.95 (r_u as a
one-period running mean, as docs/liquefaction.md, cycles = t x the motion's frequency).

Then, for the chosen layer (`--layer`; default the one whose running-mean r_u first reaches 0.8),
the constant-volume element test (cases/element/css_loose.toml, its loosest preparation:
friction 1.0) at the layer's sigma'_v0 as p0 and at the layer's CSR, with the same
criteria on its r_u (a running mean over one cycle). The two are not at the same density: the
isotropic compression does not make a sample as loose as the deposited ground (its Dr by the
element's limits is below 0; docs/element-tests.md). Written to --out.

    .venv/bin/python scripts/ground_vs_element.py [--ground out.h5 | --case cases/ground/small_loose_sine.toml] [--grains 1000]
"""

import argparse
import pathlib
import subprocess
import sys
import tempfile

import h5py
import numpy as np

import element_runs

ROOT = pathlib.Path(__file__).resolve().parents[1]
LEVELS = (0.7, 0.8, 0.95)


def running_mean(x, n):
    """The mean of each window of n samples ending at each sample (shorter at the start)."""
    c = np.cumsum(np.insert(np.asarray(x, dtype=float), 0, 0.0))
    k = np.arange(1, len(x) + 1)
    lo = np.maximum(k - n, 0)
    return (c[k] - c[lo]) / (k - lo)


def first_cycles(cycles, ru, level):
    hit = np.nonzero(ru >= level)[0]
    return float(cycles[hit[0]]) if len(hit) else float("nan")


def ground_layers(path, n_cycles):
    with h5py.File(path, "r") as f:
        import tomllib

        case = tomllib.loads(f.attrs["case_toml"])
        freq, duration = case["motion"]["frequency"], case["motion"]["duration"]
        t = f["series/time"][:]
        tau = f["series/layer_shear"][:]
        ru = f["series/layer_r_u"][:]
        por = f["series/layer_porosity"][0]
        s0 = f["layers/initial_sigma_v"][:]
        depth = f["layers/depth"][:]
    dt = t[1] - t[0]
    per = max(int(round(1.0 / freq / dt)), 1)
    rows = []
    for layer in range(len(s0)):
        amps = []
        for k in range(n_cycles):
            w = (t >= k / freq) & (t < (k + 1) / freq)
            seg = tau[w, layer]
            if len(seg):
                amps.append(np.abs(seg - seg.mean()).max())
        shaking = t <= duration
        r = running_mean(ru[:, layer], per)
        row = {
            "layer": layer,
            "depth_m": float(depth[layer]),
            "sigma_v0": float(s0[layer]),
            "porosity": float(por[layer]),
            "void_ratio": float(por[layer] / (1.0 - por[layer])),
            "csr": float(np.mean(amps) / s0[layer]),
            "csr_seed_idriss": float(0.65 * np.abs(tau[shaking, layer]).max() / s0[layer]),
        }
        for level in LEVELS:
            row[f"cycles_to_ru_{level}"] = first_cycles(t * freq, r, level)
        rows.append(row)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=str(ROOT / "target" / "release" / "sandquake"))
    ap.add_argument("--ground", help="a ground run's output (else --case is run)")
    ap.add_argument("--keep", help="where to keep the ground run's output when --case is run")
    ap.add_argument("--case", default=str(ROOT / "cases" / "ground" / "small_loose_sine.toml"))
    ap.add_argument("--layer", type=int, default=None)
    ap.add_argument("--cycles", type=int, default=5, help="cycles over which the ground's CSR is the mean amplitude")
    ap.add_argument("--grains", type=int, default=1000)
    ap.add_argument("--friction", type=float, default=1.0, help="the element's preparation friction (1.0: its loosest)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "element" / "ground_vs_element.csv"))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        ground = a.ground
        if ground is None:
            ground = a.keep or str(pathlib.Path(d) / "ground.h5")
            subprocess.run([a.binary, "run", a.case, "-q", "--threads", "1", "-o", ground], check=True)
        layers = ground_layers(ground, a.cycles)
        for row in layers:
            element_runs.show(row)
        if a.layer is None:
            reached = [r for r in layers if np.isfinite(r["cycles_to_ru_0.8"])]
            pick = min(reached, key=lambda r: r["cycles_to_ru_0.8"]) if reached else layers[len(layers) // 2]
        else:
            pick = layers[a.layer]
        sets = {
            "sample.grains": a.grains,
            "sample.preparation_friction": a.friction,
            "sample.stress": pick["sigma_v0"],
            "test.csr": round(pick["csr"], 4),
            "test.max_cycles": 20.0,
        }
        el = element_runs.run(a.binary, ROOT / "cases" / "element" / "css_loose.toml", sets, pathlib.Path(d) / "element.h5")
    at = el.attrs
    # cycles: half a cycle at each change of the shear stress's sign (the test starts at a
    # quarter cycle's rise), to a quarter cycle
    tau = el["tau"].to_numpy()
    crossings = np.cumsum(np.insert(np.signbit(tau[1:]) != np.signbit(tau[:-1]), 0, False))
    cyc = 0.5 * crossings
    per = max(int(round(2.0 * 0.02 / (el["time"].iloc[1] - el["time"].iloc[0]))), 1)  # one cycle of the case's half periods, at least while stiff
    r = running_mean(el["r_u"].to_numpy(), per)
    element = {
        "layer": f"element (friction {a.friction})",
        "depth_m": float("nan"),
        "sigma_v0": at["sigma_v0"],
        "porosity": at["void_ratio_prepared"] / (1.0 + at["void_ratio_prepared"]),
        "void_ratio": at["void_ratio_prepared"],
        "csr": sets["test.csr"],
        "csr_seed_idriss": float("nan"),
    }
    for level in LEVELS:
        element[f"cycles_to_ru_{level}"] = first_cycles(cyc, r, level)
    element_runs.show(element)
    element_runs.write_csv(a.out, layers + [element])
    print(f"wrote {a.out}")
    keys = ["layer", "depth_m", "sigma_v0", "void_ratio", "csr", "csr_seed_idriss"] + [f"cycles_to_ru_{x}" for x in LEVELS]
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for row in layers + [element]:
        print("| " + " | ".join(f"{row[k]:.3g}" if isinstance(row[k], float) else str(row[k]) for k in keys) + " |")
    print(f"the element is set against layer {pick['layer']}")


if __name__ == "__main__":
    sys.exit(main())
