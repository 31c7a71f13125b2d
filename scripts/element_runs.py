"""What the element-test study scripts share: one run of an element case by the command line,
read back as a table, and the rows they print and write."""

import csv
import pathlib
import subprocess

import sandquake.lab as lab


def run(binary, case, sets, out):
    """Runs the element case `case` with the `--set` settings `sets` ({dotted key: value}) on one
    thread into `out`, and returns `sandquake.lab.read` of it."""
    args = [str(binary), "run", str(case), "-q", "--threads", "1", "-o", str(out)]
    for k, v in sets.items():
        args += ["--set", f"{k}={v}"]
    r = subprocess.run(args, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(args)}: {r.stderr}")
    return lab.read(out)


def show(row):
    """Prints a row of results as it comes."""
    print(", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()), flush=True)


def write_csv(path, rows):
    """Writes `rows` (dicts with the same keys) to the CSV file `path`."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
