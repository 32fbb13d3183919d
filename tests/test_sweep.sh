#!/usr/bin/env bash
# `bagnold sweep`: a 2x1 grid runs, resumes (only the case without summary.txt is rerun), resumes
# a killed case from its checkpoint to the same final state, chains cases by warm starts, prints
# its cost estimate (--dry-run: only that), records a failing case and retries it, turns fake summaries into cases.csv and a phase diagram, and
# rejects bad arguments with exit code 2 without writing anything.
#
#   tests/test_sweep.sh BAGNOLD_EXECUTABLE SOURCE_DIR
set -uo pipefail

BAGNOLD="${1:?usage: test_sweep.sh BAGNOLD_EXECUTABLE SOURCE_DIR}"
SRC="${2:?usage: test_sweep.sh BAGNOLD_EXECUTABLE SOURCE_DIR}"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/bagnold-test-sweep.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT
export OMP_PROC_BIND=false

failures=0
check() {  # check DESCRIPTION COMMAND...: one line per check, the test fails at the end
  if "${@:2}"; then
    echo "ok    $1"
  else
    echo "FAIL  $1"
    failures=$((failures + 1))
  fi
}
rows() { tail -n +2 "$1" | grep -c . ; }  # data rows of a CSV file
# A scene small enough for a test; the 32 000-grain benchmark with a few steps otherwise.
SCENE="$(ls "$SRC"/inputs/*-quick.toml 2>/dev/null | head -n 1)"
STEPS=5
[ -n "$SCENE" ] || SCENE="$SRC/inputs/lammps-bench-chute.toml"
echo "scene: $SCENE"
sweep() { "$BAGNOLD" sweep "$SCENE" --steps "$STEPS" "$@"; }

# ---------------------------------------------------------------- a 2x1 grid, then a resume
OUT="$WORK/grid"
sweep --vary gravity.theta=24,26 --vary contact.mu=0.5 --out "$OUT" --jobs 2 > "$WORK/first.txt" 2>&1
rc=$?
cat "$WORK/first.txt"
check "the first sweep exits 0" test "$rc" = 0
check "cases.csv has 2 rows" test "$(rows "$OUT/cases.csv" 2>/dev/null)" = 2
check "cases.csv header" test "$(head -n 1 "$OUT/cases.csv" 2>/dev/null)" = \
  "gravity.theta,contact.mu,regime,steady_time,theta_stop,theta_flow,final_theta,status,dir"
check "both cases are done" test "$(grep -c ',done,cases/' "$OUT/cases.csv" 2>/dev/null)" = 2
for name in theta=24_mu=0.5 theta=26_mu=0.5; do
  check "$name has summary.txt and log.txt" test -s "$OUT/cases/$name/summary.txt" -a -s "$OUT/cases/$name/log.txt"
done
check "the case log starts with its command" grep -q -- "--set gravity.theta=24 --set contact.mu=0.5" "$OUT/cases/theta=24_mu=0.5/log.txt"
if command -v gnuplot > /dev/null; then
  check "phase-diagram.png is not empty" test -s "$OUT/phase-diagram.png"
else
  check "no gnuplot: a warning" grep -q "gnuplot is not on PATH" "$WORK/first.txt"
fi
check "the gnuplot script and data lie next to it" test -s "$OUT/phase-diagram.gp" -a -s "$OUT/phase-diagram.dat"

# A marker in each case folder: a rerun case starts from an empty folder, so its marker goes.
# (Without summary.txt and without a checkpoint: a case that never got far.)
touch "$OUT/cases/theta=24_mu=0.5/marker" "$OUT/cases/theta=26_mu=0.5/marker"
rm "$OUT/cases/theta=24_mu=0.5/summary.txt" "$OUT/cases/theta=24_mu=0.5/checkpoint.bin"
sweep --vary gravity.theta=24,26 --vary contact.mu=0.5 --out "$OUT" --jobs 2 > "$WORK/second.txt" 2>&1
rc=$?
cat "$WORK/second.txt"
check "the resumed sweep exits 0" test "$rc" = 0
check "the finished case is skipped" grep -qx "skip theta=26_mu=0.5 (done)" "$WORK/second.txt"
check "the finished case is untouched" test -f "$OUT/cases/theta=26_mu=0.5/marker"
check "the unfinished case is rerun" grep -qx "run theta=24_mu=0.5" "$WORK/second.txt"
check "exactly one case is rerun" test "$(grep -c '^run ' "$WORK/second.txt")" = 1
check "the rerun case started from an empty folder" test ! -e "$OUT/cases/theta=24_mu=0.5/marker"
check "the rerun case finished" test -s "$OUT/cases/theta=24_mu=0.5/summary.txt"
check "cases.csv still has 2 rows" test "$(rows "$OUT/cases.csv")" = 2

# ---------------------------------------------------------------- killed mid-case, then resumed
# The same one-case sweep uninterrupted, and killed outright (SIGKILL to the case and to the sweep,
# as a batch system's hard limit would) once the case has written a checkpoint by the clock
# (output.checkpoint_minutes, varied at one value): the rerun resumes the case from its checkpoint
# and ends with the same final.dump, byte for byte.
KILL_STEPS=100000
one_case() { "$BAGNOLD" sweep "$SCENE" --steps "$KILL_STEPS" --vary gravity.theta=26 --vary output.checkpoint_minutes=0.005 "$@"; }
one_case --out "$WORK/straight" > "$WORK/straight.txt" 2>&1
OUT="$WORK/killed"
CASE="$OUT/cases/theta=26_checkpoint_minutes=0.005"
one_case --out "$OUT" > "$WORK/killed.txt" 2>&1 &
sweep_pid=$!
for _ in $(seq 600); do
  [ -s "$CASE/checkpoint.bin" ] && break
  kill -0 "$sweep_pid" 2>/dev/null || break
  sleep 0.1
done
sleep 0.3
pkill -KILL -f -- "--out $CASE" 2>/dev/null
kill -KILL "$sweep_pid" 2>/dev/null
wait "$sweep_pid" 2>/dev/null
check "the killed case left a checkpoint and no summary" test -s "$CASE/checkpoint.bin" -a ! -e "$CASE/summary.txt"
check "the killed case left its thermo rows so far" test "$(rows "$CASE/thermo.csv" 2>/dev/null)" -ge 1
one_case --out "$OUT" > "$WORK/resumed.txt" 2>&1
rc=$?
cat "$WORK/resumed.txt"
check "the resumed sweep exits 0" test "$rc" = 0
check "the killed case is resumed from its checkpoint" grep -q "^resume theta=26_checkpoint_minutes=0.005 from its checkpoint at step" "$WORK/resumed.txt"
check "the resumed case ends as the uninterrupted one (final.dump)" \
  cmp -s "$CASE/final.dump" "$WORK/straight/cases/theta=26_checkpoint_minutes=0.005/final.dump"
check "and its thermo.csv" cmp -s "$CASE/thermo.csv" "$WORK/straight/cases/theta=26_checkpoint_minutes=0.005/thermo.csv"
# an unreadable checkpoint: said so, and the case starts again
rm "$CASE/summary.txt"
printf 'not a checkpoint' > "$CASE/checkpoint.bin"
one_case --out "$OUT" > "$WORK/unreadable.txt" 2>&1
check "an unreadable checkpoint is reported" grep -q "its checkpoint is unreadable" "$WORK/unreadable.txt"
check "and the case runs again from the start" grep -qx "run theta=26_checkpoint_minutes=0.005" "$WORK/unreadable.txt"
check "to the same final.dump" cmp -s "$CASE/final.dump" "$WORK/straight/cases/theta=26_checkpoint_minutes=0.005/final.dump"

# ---------------------------------------------------------------- chained cases and the cost estimate
OUT="$WORK/chain"
"$BAGNOLD" sweep "$SCENE" --steps 200 --vary gravity.theta=26,24 --chain gravity.theta --out "$OUT" --jobs 2 \
  > "$WORK/chain.txt" 2>&1
rc=$?
cat "$WORK/chain.txt"
check "a chained sweep exits 0" test "$rc" = 0
check "the second case starts from the first one's state" grep -q "warm start from .*cases/theta=26/checkpoint.bin" "$OUT/cases/theta=24/log.txt"
check "the first one is built" test "$(grep -c 'warm start' "$OUT/cases/theta=26/log.txt")" = 0
check "the second case ran after the first" test "$(grep -n '^done theta=26' "$WORK/chain.txt" | cut -d: -f1)" -lt \
  "$(grep -n '^run theta=24' "$WORK/chain.txt" | cut -d: -f1)"
check "a sweep prints its estimated cost first" grep -q "^  total: .* atom-steps, about" "$WORK/chain.txt"
"$BAGNOLD" sweep "$SCENE" --steps 200 --vary gravity.theta=20,22 --out "$WORK/dry" --dry-run > "$WORK/dry.txt" 2>&1
rc=$?
cat "$WORK/dry.txt"
check "--dry-run exits 0" test "$rc" = 0
check "--dry-run prints each case and the total" test "$(grep -c 'grains .* steps .* atom-steps' "$WORK/dry.txt")" = 2 -a \
  "$(grep -c '^  total:' "$WORK/dry.txt")" = 1
check "--dry-run writes nothing" test ! -e "$WORK/dry"
"$BAGNOLD" sweep "$SCENE" --steps 200 --vary gravity.theta=20,22 --chain contact.mu --out "$WORK/badchain" > /dev/null 2>&1
check "--chain of a key not varied: exit 2" test "$?" = 2

# ---------------------------------------------------------------- a failing case
# dt = 0.01 passes the scene checks but not the t_col/10 check of the run itself (exit code 2).
OUT="$WORK/failing"
sweep --vary run.dt=1e-4,0.01 --out "$OUT" --jobs 2 > "$WORK/failing.txt" 2>&1
rc=$?
cat "$WORK/failing.txt"
check "a sweep with a failed case exits 1" test "$rc" = 1
check "the good case is done" test -s "$OUT/cases/dt=1e-4/summary.txt"
check "failed.txt has the exit code" grep -qx "exit_code: 2" "$OUT/cases/dt=0.01/failed.txt"
check "cases.csv lists the failure" grep -q "^0.01,.*,failed,cases/dt=0.01$" "$OUT/cases.csv"
check "cases.csv lists the good case" grep -q "^1e-4,.*,done,cases/dt=1e-4$" "$OUT/cases.csv"
sweep --vary run.dt=1e-4,0.01 --out "$OUT" --jobs 2 > "$WORK/retry.txt" 2>&1
rc=$?
check "the failed case is retried" grep -qx "retry dt=0.01" "$WORK/retry.txt"
check "the done case is skipped" grep -qx "skip dt=1e-4 (done)" "$WORK/retry.txt"
check "it still fails: exit 1" test "$rc" = 1

# ---------------------------------------------------------------- SIGTERM: forwarded, finished cases kept
# (SIGTERM, not SIGINT: a background job of a script starts with SIGINT ignored, and the sweep
# leaves an inherited ignore alone.) The second case runs far longer than the test waits for it.
OUT="$WORK/stopped"
mkdir -p "$OUT/cases/theta=24"
printf 'regime: steady\n' > "$OUT/cases/theta=24/summary.txt"
"$BAGNOLD" sweep "$SCENE" --steps 100000000 --vary gravity.theta=24,26 --out "$OUT" --jobs 1 > "$WORK/stopped.txt" 2>&1 &
sweep_pid=$!
# Wait until the case has really started (its first line of output), then stop the sweep.
for _ in $(seq 600); do
  grep -q '^bagnold:' "$OUT/cases/theta=26/log.txt" 2>/dev/null && break
  kill -0 "$sweep_pid" 2>/dev/null || break
  sleep 0.5
done
kill -TERM "$sweep_pid"
wait "$sweep_pid"
rc=$?
cat "$WORK/stopped.txt"
check "a stopped sweep exits 128 + SIGTERM" test "$rc" = 143
check "the stopped case is reported" grep -qx "interrupted theta=26" "$WORK/stopped.txt"
check "the stopped case is not marked failed" test ! -e "$OUT/cases/theta=26/failed.txt" -a ! -e "$OUT/cases/theta=26/summary.txt"
check "the finished case is kept" test -s "$OUT/cases/theta=24/summary.txt"
check "a stopped sweep writes no cases.csv" test ! -e "$OUT/cases.csv"

# ---------------------------------------------------------------- cases.csv and the plot from summaries
# Finished cases are read, not rerun: fake summaries exercise every regime and the hysteresis marks.
OUT="$WORK/fake"
fake() {  # fake NAME REGIME THETA_STOP THETA_FLOW
  mkdir -p "$OUT/cases/$1"
  printf 'grains: 1\nregime: %s\nsteady_time: 12.5\ntheta_stop: %s\ntheta_flow: %s\nfinal_theta: 22\n' "$2" "$3" "$4" \
    > "$OUT/cases/$1/summary.txt"
}
fake theta=20_mu=0.3 no_flow nan nan
fake theta=20_mu=0.5 no_flow 19.5 21.5
fake theta=24_mu=0.3 steady nan nan
fake theta=24_mu=0.5 unstable nan nan
fake theta=28_mu=0.3 transient 23 23
mkdir -p "$OUT/cases/theta=28_mu=0.5"
printf 'grains: 1\n' > "$OUT/cases/theta=28_mu=0.5/summary.txt"  # a summary from before the regime lines
"$BAGNOLD" sweep "$SCENE" --vary gravity.theta=20,24,28 --vary contact.mu=0.3,0.5 --out "$OUT" > "$WORK/fake.txt" 2>&1
rc=$?
cat "$WORK/fake.txt"
check "an all-done sweep exits 0" test "$rc" = 0
check "an all-done sweep runs nothing" test "$(grep -c '^skip ' "$WORK/fake.txt")" = 6
check "cases.csv rows in grid order with the summary values" diff <(tail -n +2 "$OUT/cases.csv") - <<'EOF'
20,0.3,no_flow,12.5,nan,nan,22,done,cases/theta=20_mu=0.3
20,0.5,no_flow,12.5,19.5,21.5,22,done,cases/theta=20_mu=0.5
24,0.3,steady,12.5,nan,nan,22,done,cases/theta=24_mu=0.3
24,0.5,unstable,12.5,nan,nan,22,done,cases/theta=24_mu=0.5
28,0.3,transient,12.5,23,23,22,done,cases/theta=28_mu=0.3
28,0.5,,,,,,done,cases/theta=28_mu=0.5
EOF
check "hysteresis marks at theta_stop and theta_flow only" test \
  "$(grep -c '^[^#].* hysteresis ' "$OUT/phase-diagram.dat")" = 2 -a -n "$(grep '^19.5 0.5 hysteresis' "$OUT/phase-diagram.dat")"
check "a summary without regime is plotted as undecided" grep -q '^28 0.5 transient ' "$OUT/phase-diagram.dat"
check "the plot has a legend entry for each of the 5 classes" test "$(grep -c 'with points .* title "' "$OUT/phase-diagram.gp")" = 5
if command -v gnuplot > /dev/null; then
  check "phase-diagram.png of the fake sweep" test -s "$OUT/phase-diagram.png"
fi
# gnuplot missing: a warning, the script and data still written, exit 0.
rm -f "$OUT/phase-diagram.png"
PATH=/nonexistent "$BAGNOLD" sweep "$SCENE" --vary gravity.theta=20,24,28 --vary contact.mu=0.3,0.5 --out "$OUT" \
  > "$WORK/nognuplot.txt" 2>&1
rc=$?
check "without gnuplot the sweep still exits 0" test "$rc" = 0
check "without gnuplot a warning" grep -q "gnuplot is not on PATH" "$WORK/nognuplot.txt"
check "without gnuplot no png, but the script" test ! -e "$OUT/phase-diagram.png" -a -s "$OUT/phase-diagram.gp"

# ---------------------------------------------------------------- bad arguments: exit 2, nothing written
bad() {  # bad DESCRIPTION ARGS...: exit code 2, an error message, no output folder
  local out="$WORK/bad"
  "$BAGNOLD" sweep "${@:2}" --out "$out" > "$WORK/bad.txt" 2>&1
  local rc=$?
  check "$1: exit 2 (got $rc: $(head -c 160 "$WORK/bad.txt" | tr '\n' ' '))" test "$rc" = 2 -a -s "$WORK/bad.txt"
  check "$1: nothing written" test ! -e "$out"
}
bad "--vary without =" "$SCENE" --vary gravity.theta
bad "--vary without a key" "$SCENE" --vary =20,22
bad "--vary with an empty value" "$SCENE" --vary gravity.theta=20,,22
bad "--vary with a repeated value" "$SCENE" --vary gravity.theta=20,20
bad "--vary with unbalanced brackets" "$SCENE" --vary particles.frozen_types=[2
bad "the same key twice" "$SCENE" --vary gravity.theta=20 --vary gravity.theta=22
bad "an unknown key" "$SCENE" --vary gravity.nope=1,2
bad "a value out of range" "$SCENE" --vary contact.mu=0.5,-1
bad "an unknown scene file" "$WORK/no-such-scene.toml" --vary gravity.theta=20
bad "no --vary" "$SCENE"
bad "--jobs 0" "$SCENE" --vary gravity.theta=20 --jobs 0
"$BAGNOLD" sweep "$SCENE" --vary gravity.theta=20 > /dev/null 2>&1
check "no --out: exit 2" test "$?" = 2

if ((failures)); then
  echo "test_sweep: $failures check(s) failed"
  exit 1
fi
echo "test_sweep: all checks passed"
