#!/usr/bin/env bash
# Regenerate the LAMMPS reference files of the rubble-dem cross-check
# (crates/bench/tests/lammps_crosscheck.rs reads them; they are committed so the test needs no LAMMPS).
# Needs `lmp` (apt-get install -y lammps: LAMMPS 29 Sep 2021).  Usage: bench/crosscheck/run_lammps.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
data="$here/../../crates/bench/tests/data"
mkdir -p "$data"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cp "$here/in.crosscheck.lmp" "$work/"
cd "$work"
for scene in packing bridge; do
  prefix=crosscheck; [ "$scene" = bridge ] && prefix=crosscheck_bridge
  lmp -nocite -in in.crosscheck.lmp -var scene $scene -var phase gen -log log.gen.$scene > out.gen.$scene \
    || { cat out.gen.$scene; exit 1; }
  lmp -nocite -in in.crosscheck.lmp -var scene $scene -var phase run -var nsteps 1000 -log log.run.$scene \
    > out.run.$scene || { cat out.run.$scene; exit 1; }
  cp ${prefix}_start.data ${prefix}_lammps_1000.data "$data/"
  # Thermo table only (step, kinetic energy, body-body contacts, body-boulder contacts).
  awk '/^ *Step /{on=1; print; next} /^Loop time/{on=0} on' log.run.$scene > "$data/${prefix}_lammps_thermo.txt"
  echo "== $scene"; cat "$data/${prefix}_lammps_thermo.txt"
done
