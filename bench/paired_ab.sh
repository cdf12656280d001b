#!/usr/bin/env bash
# Compare two builds of the engine on one `rubble bench` case, one thread each, run AT THE SAME
# TIME on separate CPUs (swapping CPUs every round), so both see the same load on a shared VM.
# Prints B/A per round (B faster when > 1) and their median.
#
# Why: on the project's 2-core VM, back-to-back runs of one binary differ by +-15 % (steal time),
# which hides any 5-10 % change; paired concurrent runs of one binary against itself (A/A) stay
# within 0.98-1.12 (median 1.02), so a change of a few per cent shows after 4-6 rounds.
#
# usage: bench/paired_ab.sh BIN_A BIN_B [ROUNDS=6] [CASE=settled] [STEPS=10000]
#   e.g. cp target/release/rubble /tmp/rubble-before; (change, build);
#        bench/paired_ab.sh /tmp/rubble-before target/release/rubble
# Needs two CPUs and `taskset` (util-linux); run from the repository root (it finds
# ../shared/bench like `rubble bench` does).
set -euo pipefail
a=${1:?usage: bench/paired_ab.sh BIN_A BIN_B [ROUNDS] [CASE] [STEPS]}
b=${2:?usage: bench/paired_ab.sh BIN_A BIN_B [ROUNDS] [CASE] [STEPS]}
rounds=${3:-6}
case_name=${4:-settled}
steps=${5:-10000}
if [ "$(nproc)" -lt 2 ]; then
  echo "paired_ab.sh: needs 2 CPUs, this machine has $(nproc)" >&2
  exit 2
fi
command -v taskset >/dev/null || { echo "paired_ab.sh: needs taskset (apt-get install util-linux)" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
rate() { # BIN CPU OUT: the case's particle-steps/s
  taskset -c "$2" "$1" bench --steps "$steps" --cases "$case_name" --threads 1 --repeats 1 \
    --lammps never >"$3.log" 2>&1 || { echo "paired_ab.sh: $1 failed, see below" >&2; cat "$3.log" >&2; exit 1; }
  awk -v c="$case_name" '$1 == c {print $5}' "$3.log" >"$3"
}
ratios=()
for r in $(seq "$rounds"); do
  if [ $((r % 2)) = 1 ]; then ca=0; cb=1; else ca=1; cb=0; fi
  rate "$a" "$ca" "$tmp/a" & pid=$!
  rate "$b" "$cb" "$tmp/b"
  wait "$pid"
  ra=$(cat "$tmp/a"); rb=$(cat "$tmp/b")
  q=$(awk -v x="$rb" -v y="$ra" 'BEGIN {printf "%.3f", x / y}')
  ratios+=("$q")
  echo "round $r: A (cpu $ca) $ra, B (cpu $cb) $rb particle-steps/s, B/A $q"
done
printf '%s\n' "${ratios[@]}" | sort -n | awk '{v[NR] = $1} END {
  m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
  printf "median B/A over %d rounds: %.3f (range %s-%s)\n", NR, m, v[1], v[NR]}'
