#!/bin/bash
# Alternates the LAMMPS peer and sandquake on the same dry shaking scene, one thread and two
# (LAMMPS on two MPI ranks), ROUNDS times: the A B A B comparison of docs/performance.md.
# Usage: scripts/bench_vs_lammps.sh N STEPS [ROUNDS]   (sandquake built with cargo build --release)
set -euo pipefail
N=${1:?N}; STEPS=${2:?STEPS}; ROUNDS=${3:-2}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PEER=${PEER:-$ROOT/../shared/bench/lammps/run.sh}
export WORK=${WORK:-/tmp/lammps-work}
SQ=$ROOT/target/release/sandquake
for _ in $(seq "$ROUNDS"); do
  "$PEER" "$N" 1 "$STEPS" 2>&1 | grep particle_steps_per_s | tail -1
  "$SQ" bench --particles "$N" --steps "$STEPS" --threads 1 | tail -1
  MODE=mpi "$PEER" "$N" 2 "$STEPS" 2>&1 | grep particle_steps_per_s | tail -1
  "$SQ" bench --particles "$N" --steps "$STEPS" --threads 2 | tail -1
done
