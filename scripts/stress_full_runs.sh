#!/usr/bin/env bash
# Full runs of every stress case (docs/accuracy.md, "Stress cases: full runs"); a case of more
# than 3 million steps runs its first 3 million. Usage: scripts/stress_full_runs.sh [OUT_DIR]
# (needs `cargo build --release`). Prints each run's summary; outputs go to OUT_DIR.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/sandquake-stress}
mkdir -p "$out"
for f in cases/stress/*.toml; do
  b=$(basename "$f" .toml)
  case $b in packing*) continue;; esac
  dt=$(./target/release/sandquake check "$f" 2>/dev/null | awk '/^  dt /{print $2}')
  until=()
  if [ -n "$dt" ]; then
    lim=$(python3 -c "print(min(0.2, 3e6*$dt))")
    [ "$lim" != "0.2" ] && until=(--until "$lim")
  fi
  echo "=== $b dt=$dt ${until[*]}"
  start=$(date +%s.%N)
  ./target/release/sandquake run "$f" -q "${until[@]}" -o "$out/$b.h5" 2>&1 | grep -v "^  settling"
  echo "wall $(python3 -c "print(round($(date +%s.%N) - $start, 1))") s"
done
