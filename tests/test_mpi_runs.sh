#!/usr/bin/env bash
# `bagnold run` under mpirun as a user runs it: the LAMMPS benchmark on 1, 2 and 4 ranks gives
# the same final.dump bit for bit and the same thermo.csv; the log, summary.txt and run.h5 record
# the ranks and the decomposition; a checkpoint written on 4 ranks continues on 2 ranks to the
# same final state as the uninterrupted 1-rank run (reference: that run); the energy budget and
# the mean-square displacement agree across rank counts and restarts.
set -euo pipefail
bagnold=$1
source_dir=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mpi=(mpirun --oversubscribe -x OMP_NUM_THREADS=1 -x OMP_PROC_BIND=false)
scene="$source_dir/inputs/lammps-bench-chute.toml"
# the full list: the bitwise comparisons below need force sums that do not depend on the ranks
common=(--thermo-every 50 --no-progress --set output.checkpoint_every=300 --set run.neighbor_list=full)
fail() { echo "FAIL: $*" >&2; exit 1; }

snap=(--set output.snapshot_every=300)
OMP_NUM_THREADS=1 "$bagnold" run "$scene" --steps 600 --out "$work/one" "${common[@]}" "${snap[@]}" > "$work/one.log"
for n in 2 4; do
  "${mpi[@]}" -np $n "$bagnold" run "$scene" --steps 600 --out "$work/r$n" "${common[@]}" "${snap[@]}" > "$work/r$n.log"
  cmp "$work/one/final.dump" "$work/r$n/final.dump" || fail "final.dump on $n ranks differs from 1 rank"
  # energies are sums over grains in another order: equal to the 12 printed digits
  cmp "$work/one/thermo.csv" "$work/r$n/thermo.csv" || fail "thermo.csv on $n ranks differs from 1 rank"
  grep -q "^ranks: $n$" "$work/r$n/summary.txt" || fail "summary.txt does not record $n ranks"
  grep -q "x $n ranks" "$work/r$n.log" || fail "the log does not show $n ranks"
done
grep -q "^decomposition: 4 x 1$" "$work/r4/summary.txt" || fail "4 ranks on the 40 x 20 box should cut x only"
# each rank writes its own rows of a snapshot file: the 4-rank files, read with h5py through
# run.h5's links, hold the 1-rank run's grains bit for bit once sorted by id
/usr/bin/python3 - "$work/one" "$work/r4" <<'PY' || fail "the 4-rank snapshots differ from the 1-rank run's"
import sys
import h5py
import numpy as np
def grains(run, step):
    s = h5py.File(run + "/run.h5", "r")["snapshots/step_%010d" % step]
    order = np.argsort(s["id"][:])
    return {k: s[k][:][order] for k in ("id", "type", "radius", "x", "v", "omega")}
for step in (300, 600):
    a, b = grains(sys.argv[1], step), grains(sys.argv[2], step)
    bad = [k for k in a if a[k].shape != b[k].shape or not np.array_equal(a[k], b[k])]
    if bad or len(a["id"]) == 0:
        sys.exit("step %d: %s differ" % (step, bad))
PY
if command -v h5dump > /dev/null; then
  h5dump -a /scene/ranks "$work/r4/run.h5" | grep -q "(0): 4" || fail "run.h5 does not record the ranks"
fi

# 4 ranks to step 300 (checkpoint), then 2 ranks on to 600, against the 1-rank run
"${mpi[@]}" -np 4 "$bagnold" run "$scene" --steps 300 --out "$work/moved" "${common[@]}" > /dev/null
"${mpi[@]}" -np 2 "$bagnold" run "$scene" --restart "$work/moved" --steps 600 "${common[@]}" > "$work/moved.log"
grep -q "restarted from" "$work/moved.log" || fail "the 2-rank run did not restart"
cmp "$work/one/final.dump" "$work/moved/final.dump" || fail "4 -> 2 rank restart does not continue the same run"
cmp "$work/one/thermo.csv" "$work/moved/thermo.csv" || fail "4 -> 2 rank restart: thermo.csv differs"

# the energy budget on 2 ranks, and from a 2-rank checkpoint on 1 rank, against the 1-rank run: the
# same to rounding (the ranks sum their grains in another order), closure included
budget=(--set run.energy_budget=true)
OMP_NUM_THREADS=1 "$bagnold" run "$scene" --steps 600 --out "$work/e1" "${common[@]}" "${budget[@]}" > /dev/null
"${mpi[@]}" -np 2 "$bagnold" run "$scene" --steps 600 --out "$work/e2" "${common[@]}" "${budget[@]}" > /dev/null
"${mpi[@]}" -np 2 "$bagnold" run "$scene" --steps 300 --out "$work/em" "${common[@]}" "${budget[@]}" > /dev/null
OMP_NUM_THREADS=1 "$bagnold" run "$scene" --restart "$work/em" --steps 600 "${common[@]}" "${budget[@]}" > /dev/null
same_budget() {  # the last rows' budget columns within 1e-9 of the losses
  paste -d, <(tail -n 1 "$1") <(tail -n 1 "$2") | awk -F, -v h="$(head -n 1 "$1")" '
    BEGIN { n = split(h, name, ","); for (k = 1; k <= n; ++k) c[name[k]] = k }
    { scale = $c["loss_normal_damping"] + $c["loss_friction"]; bad = !(scale > 0)
      for (k = c["elastic"]; k <= n; ++k) { d = $k - $(k + n); if (d < 0) d = -d; if (d > 1e-9 * scale) bad = 1 } }
    END { exit bad }'
}
same_budget "$work/e1/thermo.csv" "$work/e2/thermo.csv" || fail "the budget on 2 ranks differs from 1 rank"
same_budget "$work/e1/thermo.csv" "$work/em/thermo.csv" || fail "the budget after a 2 -> 1 rank restart differs"

# the mean-square displacement's references travel with their grains: on 4 ranks, where grains
# change rank, and after a 4 -> 2 rank restart, its columns match the 1-rank run's to rounding
msd=(--set profiles.sample_every=50 --set profiles.window=0.01)
OMP_NUM_THREADS=1 "$bagnold" run "$scene" --steps 600 --out "$work/m1" "${common[@]}" "${msd[@]}" > /dev/null
"${mpi[@]}" -np 4 "$bagnold" run "$scene" --steps 600 --out "$work/m4" "${common[@]}" "${msd[@]}" > /dev/null
"${mpi[@]}" -np 4 "$bagnold" run "$scene" --steps 300 --out "$work/mm" "${common[@]}" "${msd[@]}" > /dev/null
"${mpi[@]}" -np 2 "$bagnold" run "$scene" --restart "$work/mm" --steps 600 "${common[@]}" "${msd[@]}" > /dev/null
migrated=$(sed -n 's/^migrated_grains: //p' "$work/m4/summary.txt")
[ "${migrated:-0}" -gt 0 ] || fail "no grain changed rank in the 4-rank run: the MSD check would not test migration"
same_msd() {  # every row's msd_y and msd_z within 1e-9 of the 1-rank run's, and at least one measured
  paste -d, "$1" "$2" | awk -F, -v h="$(head -n 1 "$1")" '
    BEGIN { n = split(h, name, ","); for (k = 1; k <= n; ++k) c[name[k]] = k }
    NR > 1 { for (k = c["msd_y"]; k <= c["msd_z"]; ++k) {
               if ($k == "nan" && $(k + n) == "nan") continue
               ++measured; d = $k - $(k + n); if (d < 0) d = -d; s = $k < 0 ? -$k : $k
               if (!(d <= 1e-9 * s + 1e-15)) bad = 1 } }
    END { exit bad || measured == 0 }'
}
same_msd "$work/m1/thermo.csv" "$work/m4/thermo.csv" || fail "the MSD on 4 ranks differs from 1 rank"
same_msd "$work/m1/thermo.csv" "$work/mm/thermo.csv" || fail "the MSD after a 4 -> 2 rank restart differs"

# ranks x threads: 2 ranks of 2 threads each (forces do not depend on the thread count)
mpirun --oversubscribe -x OMP_NUM_THREADS=2 -x OMP_PROC_BIND=false --bind-to none -np 2 "$bagnold" run "$scene" --steps 600 \
  --out "$work/hybrid" "${common[@]}" > /dev/null
cmp "$work/one/final.dump" "$work/hybrid/final.dump" || fail "2 ranks x 2 threads differ from 1 rank"

# a decomposition that does not match the rank count: exit 2, the key named, no output written
set +e
"${mpi[@]}" -np 2 "$bagnold" run "$scene" --steps 10 --out "$work/bad" --set 'run.decomposition=[3,1]' --no-progress 2> "$work/bad.err"
code=$?
set -e
[ $code -ne 0 ] || fail "a [3, 1] decomposition on 2 ranks ran"
grep -q "run.decomposition" "$work/bad.err" || fail "the error does not name run.decomposition: $(cat "$work/bad.err")"
[ "$(grep -c "run.decomposition" "$work/bad.err")" -eq 1 ] || fail "the error is printed more than once"
[ ! -e "$work/bad/thermo.csv" ] || fail "a refused run wrote thermo.csv"
echo "mpi runs: all checks passed"
