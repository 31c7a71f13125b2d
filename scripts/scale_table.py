#!/usr/bin/env python3
"""The scaling tool's table (docs/real-sand.md, "The scaling tool"): a prototype written as a
model case on a base ground by each law (sandquake.scale), every group and quantity of the
prototype, the law's model and the written model as `check` measures it.

    .venv/bin/python scripts/scale_table.py [--prototype cases/prototypes/loose_fine_sand_4m.toml]
        [--base cases/ground/small_loose_sine.toml] [--out docs/real-sand/scale_small_loose.csv]

About 15 s per law on the 2,000-grain ground. The model cases go to a scratch directory
(--cases to keep them).
"""

import argparse
import pathlib
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import element_runs  # noqa: E402
from sandquake import scale as sc  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--prototype", default=str(ROOT / "cases/prototypes/loose_fine_sand_4m.toml"))
    ap.add_argument("--base", default=str(ROOT / "cases/ground/small_loose_sine.toml"))
    ap.add_argument("--out", default=str(ROOT / "docs/real-sand/scale_small_loose.csv"))
    ap.add_argument("--cases", default=None, help="a directory to keep the written model cases in")
    a = ap.parse_args()
    where = pathlib.Path(a.cases) if a.cases else pathlib.Path(tempfile.mkdtemp(prefix="sq-scale-"))
    models = {law: sc.scale(a.prototype, a.base, law, where / f"{law}.toml", overwrite=True) for law in sc.LAWS}
    rows = []
    for i, r in enumerate(next(iter(models.values())).rows):
        row = {"quantity": r["name"], "prototype": r["prototype"]}
        for law, m in models.items():
            q = m.rows[i]
            row[f"{law} law"] = q["law"]
            row[f"{law} model"] = q["model"]
        rows.append(row)
    element_runs.write_csv(a.out, rows)
    fmt = lambda v: "-" if v is None else f"{v:.3g}"  # noqa: E731
    print("N = H_p / H_m = " + ", ".join(f"{law} {m.geometric_factor:.4g}" for law, m in models.items()))
    print("| quantity | prototype | " + " | ".join(f"{law}: law | {law}: model" for law in models) + " |")
    print("|---" * (2 + 2 * len(models)) + "|")
    for row in rows:
        print("| " + " | ".join([row["quantity"]] + [fmt(v) for k, v in row.items() if k != "quantity"]) + " |")
    print(f"wrote {a.out}; model cases in {where}")


if __name__ == "__main__":
    main()
