#!/usr/bin/env bash
# Compares the speed of two sandquake builds side by side, A B A B: the dry bench at N = 239 and
# N = 20,000 on one thread, and paper cases 1 and 2 on one thread (their wall_time_s).
#
# Usage: scripts/ab_speed.sh OLD_BINARY NEW_BINARY [OLD_ROOT] [ROUNDS]
#   OLD_ROOT: the old build's tree, whose cases/paper the old binary runs (default: this tree);
#   ROUNDS: A B pairs per measurement (default 3).
# Prints one line per run (build, what, rate or wall time) and the medians; needs h5py (in
# $PYTHON, default python3; the test command's .venv has it).
# Run nothing else on the machine meanwhile (2 cores: a second job halves the numbers).
set -euo pipefail
cd "$(dirname "$0")/.."
old=$1
new=$2
old_root=${3:-.}
rounds=${4:-3}
py=${PYTHON:-python3}
only=${ONLY:-bench239 bench20000 case1 case2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

bench() { # binary particles steps -> particle-steps/s
  "$1" bench --particles "$2" --steps "$3" --threads 1 --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_s"])'
}
case_wall() { # binary root case -> wall s
  "$1" run "$2/cases/paper/$3.toml" -q --threads 1 -o "$work/$3.h5" >/dev/null 2>&1
  "$py" -c 'import h5py,sys; print(h5py.File(sys.argv[1])["/"].attrs["wall_time_s"])' "$work/$3.h5"
}

declare -A results
for what in $only; do
  for r in $(seq "$rounds"); do
    for build in old new; do
      bin=$old; root=$old_root
      [ "$build" = new ] && { bin=$new; root=.; }
      case $what in
        bench239) v=$(bench "$bin" 239 200000) ;;
        bench20000) v=$(bench "$bin" 20000 5000) ;;
        case1|case2) v=$(case_wall "$bin" "$root" "$what") ;;
      esac
      echo "$build $what $v"
      results[$build-$what]="${results[$build-$what]:-} $v"
    done
  done
done
echo "medians (bench: particle-steps/s, higher is faster; cases: wall s, lower is faster):"
for what in $only; do
  python3 - "$what" ${results[old-$what]} -- ${results[new-$what]} <<'EOF'
import statistics, sys
what = sys.argv[1]
rest = sys.argv[2:]
k = rest.index("--")
old = [float(x) for x in rest[:k]]
new = [float(x) for x in rest[k + 1:]]
mo, mn = statistics.median(old), statistics.median(new)
print(f"  {what:<11} old {mo:.4g}  new {mn:.4g}  new/old {mn / mo:.3f}  (old {min(old):.4g}-{max(old):.4g}, new {min(new):.4g}-{max(new):.4g})")
EOF
done
