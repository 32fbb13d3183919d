#!/usr/bin/env bash
# bagnold run end to end: run.h5 (h5dump-valid, h5diff-identical across a restart), restart bit
# identity (2N steps against N + restart + N, compared byte for byte in final.dump, thermo.csv and
# run.h5), SIGTERM writes a checkpoint and the restart continues the same run, a restart with a
# different scene is refused, a warm start carries a state on bit for bit and skips the
# preparation, an older checkpoint (MSD references by gid) restarts,
# thermo.csv grows while the run goes, `bagnold analyze` makes every plot from the
# real data, ParaView's XDMF reader and the Python example open the run's files, and the host
# backend is picked as run/BackendChoice.hpp says.
# Usage: test_run_outputs.sh BAGNOLD_BINARY SOURCE_DIR
set -u
BIN=$1
SRC=$2
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
pass() { echo "ok: $*"; }

cat > "$WORK/scene.toml" <<'TOML'
name = "outputs"
dimension = 3
[base]
kind = "disordered_monolayer"
[pile]
length = 6
width = 6
height = 4
[gravity]
theta = 26.0
[profiles]
sample_every = 20
window = 0.1
stress = true
[run]
dt = 1e-4
steps = 4000
thermo_every = 200
[output]
dir = "unused"
snapshot_every = 1000
checkpoint_every = 2000
TOML
run() { "$BIN" run "$WORK/scene.toml" --no-progress "$@" > /dev/null 2> "$WORK/stderr"; }

run --out "$WORK/a" || fail "straight run: $(cat "$WORK/stderr")"
run --out "$WORK/b" --steps 2000 || fail "first half: $(cat "$WORK/stderr")"
"$BIN" run --restart "$WORK/b" --steps 4000 --no-progress > /dev/null 2> "$WORK/stderr" || fail "restart: $(cat "$WORK/stderr")"
for f in final.dump thermo.csv; do
  cmp -s "$WORK/a/$f" "$WORK/b/$f" && pass "restart: $f identical" || fail "restart: $f differs"
done
if command -v h5diff > /dev/null; then
  # resolved_toml names the scene file and run.steps, which a restart may change; profile sums are
  # atomic adds whose order follows thread timing, so they agree to rounding, not always bit for bit
  h5diff -q -p 1e-12 --exclude-path /scene/resolved_toml "$WORK/a/run.h5" "$WORK/b/run.h5" &&
    pass "restart: run.h5 the same (h5diff)" || fail "restart: run.h5 differs (h5diff)"
fi
# the energy budget (run.energy_budget) continues across a restart bit for bit, its dissipation
# profiles reach run.h5, and the closure stays within the integrator's error (tests/test_energy_budget.cpp)
run --out "$WORK/ea" --set run.energy_budget=true || fail "budget run: $(cat "$WORK/stderr")"
run --out "$WORK/eb" --steps 2000 --set run.energy_budget=true || fail "budget, first half: $(cat "$WORK/stderr")"
"$BIN" run --restart "$WORK/eb" --steps 4000 --no-progress > /dev/null 2> "$WORK/stderr" || fail "budget restart: $(cat "$WORK/stderr")"
cmp -s "$WORK/ea/thermo.csv" "$WORK/eb/thermo.csv" && pass "restart: the budget's thermo.csv identical" ||
  fail "restart: the budget's thermo.csv differs"
head -n 1 "$WORK/ea/thermo.csv" | grep -q ",loss_friction,.*,closure$" && pass "thermo.csv has the budget columns" ||
  fail "thermo.csv lacks the budget columns"
awk -F, 'NR == 1 { for (k = 1; k <= NF; ++k) c[$k] = k; next }
  { lost = $c["loss_normal_damping"] + $c["loss_tangential_damping"] + $c["loss_friction"] + $c["loss_opened"];
    cl = $c["closure"] < 0 ? -$c["closure"] : $c["closure"] }
  END { exit !(lost > 0 && cl < 0.01 * lost) }' "$WORK/ea/thermo.csv" &&
  pass "budget closure below 1 % of the losses" || fail "budget closure above 1 % of the losses"
if command -v h5dump > /dev/null; then
  h5dump -n "$WORK/ea/run.h5" | grep -q "/profiles/window_0000/dissipation_friction" &&
    pass "run.h5 holds the dissipation profiles" || fail "run.h5 lacks the dissipation profiles"
fi
# a checkpoint from before the grains carried their own MSD references (dense by gid, bagnold
# 32168e9: tests/data/msd-by-gid-checkpoint) restarts, and the MSD goes on as that version's did
old="$WORK/msd-by-gid"
mkdir -p "$old"
for f in config.resolved.toml thermo.csv; do cp "$SRC/tests/data/msd-by-gid-checkpoint/$f" "$old/"; done
for f in checkpoint.bin run.h5; do gunzip -c "$SRC/tests/data/msd-by-gid-checkpoint/$f.gz" > "$old/$f"; done
if OMP_NUM_THREADS=1 "$BIN" run --restart "$old" --steps 11000 --threads 1 --no-progress > /dev/null 2> "$WORK/stderr"; then
  paste -d, <(tail -n 2 "$old/thermo.csv") "$SRC/tests/data/msd-by-gid-checkpoint/continued.csv" | awk -F, '
    { n = NF / 2; for (k = n - 1; k <= n; ++k) { d = $k - $(k + n); if (d < 0) d = -d
        if (!(d <= 1e-9 * ($(k + n) < 0 ? -$(k + n) : $(k + n)))) bad = 1 } }
    END { exit bad || NR != 2 }' && pass "an MSD-by-gid checkpoint restarts with the same MSD" ||
    fail "the MSD after restarting a by-gid checkpoint differs: $(tail -n 2 "$old/thermo.csv" | tr '\n' ' ')"
else
  fail "an MSD-by-gid checkpoint does not restart: $(cat "$WORK/stderr")"
fi
if command -v h5dump > /dev/null; then
  h5dump "$WORK/a/run.h5" > /dev/null 2>&1 && pass "h5dump reads run.h5" || fail "h5dump rejects run.h5"
  n=$(h5dump -n "$WORK/a/run.h5" | grep -c "group      /profiles/window_")
  [ "$n" -ge 3 ] && pass "$n profile windows" || fail "expected at least 3 profile windows, found $n"
fi
grep -q "snapshots/step_0000004000.h5:/x" "$WORK/a/run.xmf" && pass "run.xmf lists the snapshots" || fail "run.xmf lacks a snapshot"
[ ! -e "$WORK/a/run.h5.tmp" ] || fail "run.h5.tmp left behind"
# ParaView's own XDMF reader (pvbatch) opens run.xmf: the snapshot times (steps 1000 to 4000 of
# dt = 1e-4), every grain, the fields, and the last snapshot's velocities as final.dump has them
if command -v pvbatch > /dev/null; then
  pvbatch --force-offscreen-rendering "$SRC/tests/xdmf_check.py" "$WORK/a/run.xmf" > "$WORK/pv.log" 2>&1
  grains=$(sed -n 's/^grains: //p' "$WORK/a/summary.txt")
  vmax=$(awk 'NR > 9 { for (c = 7; c <= 9; ++c) { a = $c < 0 ? -$c : $c; if (a > m) m = a } } END { printf "%.10g", m }' "$WORK/a/final.dump")
  [ "$(sed -n 's/^TIMES //p' "$WORK/pv.log")" = "0.1 0.2 0.3 0.4" ] && pass "ParaView: run.xmf has the 4 snapshot times" ||
    fail "ParaView: times '$(sed -n 's/^TIMES //p' "$WORK/pv.log")' ($(tail -n 3 "$WORK/pv.log"))"
  [ "$(sed -n 's/^POINTS //p' "$WORK/pv.log")" = "$grains" ] && pass "ParaView: $grains points, as summary.txt's grains" ||
    fail "ParaView: $(sed -n 's/^POINTS //p' "$WORK/pv.log") points for $grains grains"
  arrays=$(sed -n 's/^ARRAYS //p' "$WORK/pv.log")
  for a in id:1 type:1 radius:1 v:3 omega:3; do
    [[ " $arrays " == *" $a "* ]] || fail "ParaView: no point array $a in '$arrays'"
  done
  [ "$(sed -n 's/^VELOCITY_MAX_ABS //p' "$WORK/pv.log")" = "$vmax" ] && pass "ParaView: the last snapshot's max |v| = final.dump's ($vmax)" ||
    fail "ParaView: max |v| $(sed -n 's/^VELOCITY_MAX_ABS //p' "$WORK/pv.log"), final.dump $vmax"
else
  fail "pvbatch is not installed (scripts/setup.sh --tests installs paraview and python3-paraview)"
fi

# a restart with a different scene is refused, naming the difference, and writes nothing
before=$(stat -c %Y "$WORK/b/thermo.csv")
"$BIN" run "$WORK/scene.toml" --restart "$WORK/b" --set contact.mu=0.3 --no-progress > /dev/null 2> "$WORK/stderr"
rc=$?
[ $rc -eq 2 ] && grep -q "differs from the scene of checkpoint" "$WORK/stderr" && pass "changed scene refused" ||
  fail "changed scene: rc $rc, $(cat "$WORK/stderr")"
[ "$(stat -c %Y "$WORK/b/thermo.csv")" = "$before" ] || fail "a refused restart touched thermo.csv"

# SIGTERM: a checkpoint at a step boundary, exit 143, no summary.txt; the restart continues the run
"$BIN" run "$WORK/scene.toml" --out "$WORK/c" --steps 400000 --set output.checkpoint_every=0 --no-progress > "$WORK/c.log" 2>&1 &
pid=$!
for _ in $(seq 100); do [ -s "$WORK/c/config.resolved.toml" ] && break; sleep 0.1; done
sleep 1.5
kill -TERM $pid
wait $pid
rc=$?
[ $rc -eq 143 ] && pass "SIGTERM: exit 143" || fail "SIGTERM: exit code $rc"
[ -s "$WORK/c/checkpoint.bin" ] && pass "SIGTERM: checkpoint written" || fail "SIGTERM: no checkpoint"
[ ! -e "$WORK/c/summary.txt" ] || fail "SIGTERM: summary.txt written for an unfinished run"
grep -q "continue with: bagnold run --restart" "$WORK/c.log" || fail "SIGTERM: no restart hint"
at=$(sed -n 's/.*SIGTERM at step \([0-9]*\).*/\1/p' "$WORK/c.log")
if [ -n "$at" ]; then
  total=$((at + 1500))
  "$BIN" run --restart "$WORK/c" --steps $total --no-progress > /dev/null 2> "$WORK/stderr" || fail "restart after SIGTERM: $(cat "$WORK/stderr")"
  run --out "$WORK/d" --steps $total --set output.checkpoint_every=0 || fail "straight run to $total"
  cmp -s "$WORK/c/final.dump" "$WORK/d/final.dump" && pass "SIGTERM at step $at + restart = straight run of $total steps" ||
    fail "SIGTERM restart differs from the straight run"
else
  fail "SIGTERM: no step in the message: $(cat "$WORK/c.log")"
fi

# a warm start from b's checkpoint at step 2000, with the same scene (no tilt, 2000 more steps):
# the very state, history included, so it ends where the straight run a ends after 4000 steps
# (final.dump byte for byte but its TIMESTEP line: the warm start's clock began at 0)
run --out "$WORK/b2" --steps 2000 || fail "first half again: $(cat "$WORK/stderr")"
run --out "$WORK/w" --from "$WORK/b2" --steps 2000 || fail "warm start: $(cat "$WORK/stderr")"
cmp -s <(sed 1,2d "$WORK/a/final.dump") <(sed 1,2d "$WORK/w/final.dump") && pass "warm start: the state carries on bit for bit" ||
  fail "warm start: final.dump differs from the straight run's"
[ "$(sed -n 2p "$WORK/w/final.dump")" = 2000 ] && pass "warm start: its clock starts at 0" || fail "warm start: step $(sed -n 2p "$WORK/w/final.dump")"
grep -q "^warm_start = " "$WORK/w/config.resolved.toml" && pass "warm start: recorded in config.resolved.toml" ||
  fail "warm start: not in config.resolved.toml"
# a warm start at another angle from a gzip-compressed checkpoint, skipping a cold_start_only segment
gzip -c "$WORK/b2/checkpoint.bin" > "$WORK/state.ckpt.gz"
printf '\n[[tilt]]\ntheta = 40.0\nduration = 1.0\ncold_start_only = true\n' >> "$WORK/scene.toml"
run --out "$WORK/g" --from "$WORK/state.ckpt.gz" --steps 200 --set gravity.theta=20 || fail "warm start from .gz: $(cat "$WORK/stderr")"
[ "$(tail -n 1 "$WORK/g/thermo.csv" | cut -d, -f6)" = 20 ] && pass "warm start: the scene's angle, the preparation left out" ||
  fail "warm start: theta $(tail -n 1 "$WORK/g/thermo.csv" | cut -d, -f6)"
run --out "$WORK/cold" --steps 200 --set gravity.theta=20 || fail "cold start: $(cat "$WORK/stderr")"
[ "$(tail -n 1 "$WORK/cold/thermo.csv" | cut -d, -f6)" = 40 ] && pass "a cold start holds the preparation segment" ||
  fail "cold start: theta $(tail -n 1 "$WORK/cold/thermo.csv" | cut -d, -f6)"
run --out "$WORK/bad" --from "$WORK/scene.toml" || true
grep -q "not a bagnold checkpoint" "$WORK/stderr" && [ ! -e "$WORK/bad/thermo.csv" ] && pass "a warm start from a non-checkpoint: refused, nothing written" ||
  fail "warm start from a non-checkpoint: $(cat "$WORK/stderr")"

# thermo.csv grows row by row while the run goes
"$BIN" run "$WORK/scene.toml" --out "$WORK/live" --steps 400000 --no-progress > /dev/null 2>&1 &
pid=$!
for _ in $(seq 100); do [ "$(wc -l < "$WORK/live/thermo.csv" 2>/dev/null || echo 0)" -ge 3 ] && break; sleep 0.1; done
rows=$(wc -l < "$WORK/live/thermo.csv" 2>/dev/null || echo 0)
kill -TERM $pid; wait $pid
[ "$rows" -ge 3 ] && pass "thermo.csv has $rows lines while the run goes" || fail "thermo.csv has $rows lines while the run goes"

# analyze: every plot from the real run, non-empty
"$BIN" analyze "$WORK/a" > "$WORK/analyze.log" 2>&1 && pass "analyze ran" || fail "analyze: $(cat "$WORK/analyze.log")"
[ -s "$WORK/a/analysis/summary.json" ] && [ -s "$WORK/a/analysis/summary.md" ] || fail "analyze: no summary"
pngs=0
for p in "$WORK"/a/analysis/*.png; do
  [ -s "$p" ] && pngs=$((pngs + 1)) || fail "empty plot $p"
done
[ $pngs -ge 6 ] && pass "$pngs plots" || fail "only $pngs plots"
# run-summary.json holds summary.txt's entries: numbers as numbers, "nan" as null, a repeated key
# as a list; and the version and commit that `bagnold --version` prints
python3 - "$WORK/a" "$("$BIN" --version)" > "$WORK/json.log" 2>&1 <<'PY' && pass "run-summary.json matches summary.txt and --version" || fail "run-summary.json: $(cat "$WORK/json.log")"
import json, math, sys
run, version = sys.argv[1], sys.argv[2]
j = json.load(open(run + "/run-summary.json"))
seen = {}
for line in open(run + "/summary.txt"):
    key, _, text = line.rstrip("\n").partition(": ")
    seen.setdefault(key, []).append(text)
assert list(j) == list(seen), "keys differ: %s / %s" % (list(j), list(seen))
for key, texts in seen.items():
    values = j[key] if isinstance(j[key], list) else [j[key]]
    assert len(values) == len(texts), key
    for v, t in zip(values, texts):
        if v is None:
            assert t == "nan", (key, t)
        elif isinstance(v, (int, float)):
            assert not isinstance(v, bool) and math.isclose(v, float(t), rel_tol=1e-15), (key, v, t)
        else:
            assert v == t, (key, v, t)
assert isinstance(j["grains"], int) and isinstance(j["wall_seconds"], float)
assert version == "bagnold %s (commit %s)" % (j["version"], j["commit"]), (version, j["version"], j["commit"])
assert open(run + "/config.resolved.toml").readline().strip() == "# written by " + version
PY
h5dump -a /bagnold_commit "$WORK/a/run.h5" 2>/dev/null | grep -q "$(sed -n 's/^commit: //p' "$WORK/a/summary.txt")" &&
  pass "run.h5 records the commit" || fail "run.h5 lacks the commit attribute"

# the Python example (h5py + matplotlib) opens the real run.h5 and draws its profiles
python3 "$SRC/examples/python/plot_profiles.py" "$WORK/a" --out "$WORK/py-profiles.png" > "$WORK/py.log" 2>&1 &&
  [ -s "$WORK/py-profiles.png" ] && grep -q "windows; bulk phi" "$WORK/py.log" && ! grep -q nan "$WORK/py.log" &&
  pass "examples/python/plot_profiles.py: $(cat "$WORK/py.log")" || fail "examples/python/plot_profiles.py: $(cat "$WORK/py.log")"
echo "garbage" > "$WORK/b/run.h5"
"$BIN" analyze "$WORK/b" > /dev/null 2> "$WORK/stderr"
rc=$?
[ $rc -eq 2 ] && grep -q "run.h5" "$WORK/stderr" && pass "broken run.h5: exit 2 naming the file" || fail "broken run.h5: rc $rc"

# a usage error: exit 2 and one short line naming the option
"$BIN" run "$WORK/scene.toml" --steps -5 > /dev/null 2> "$WORK/stderr"
rc=$?
[ $rc -eq 2 ] && grep -q -- "--steps" "$WORK/stderr" && [ "$(wc -c < "$WORK/stderr")" -lt 200 ] &&
  pass "--steps -5: exit 2, '$(head -n 1 "$WORK/stderr")'" || fail "--steps -5: exit $rc, $(wc -c < "$WORK/stderr") bytes"

# the backend pick: a named backend is kept (OpenMP with one thread too); one thread with no
# backend named runs on Serial; with nothing named this small pile runs on Serial and says why
pick() {
  rm -rf "$WORK/pick"
  "$BIN" run "$WORK/scene.toml" --steps 10 --out "$WORK/pick" --no-progress "$@" > "$WORK/pick.log" 2>&1
}
summary_key() { sed -n "s/^$1: //p" "$WORK/pick/summary.txt" 2>/dev/null; }
if pick --backend serial && pick --backend openmp --threads 1; then
  [ "$(summary_key backend)" = "OpenMP (1 threads)" ] && [ -z "$(summary_key backend_pick)" ] &&
    pass "backend pick: OpenMP with one thread, named, is kept" ||
    fail "backend pick: --backend openmp --threads 1 ran $(summary_key backend), '$(summary_key backend_pick)'"
  pick --threads 1 && [ "$(summary_key backend)" = "Serial (1 threads)" ] &&
    summary_key backend_pick | grep -q "one thread" && pass "backend pick: --threads 1 runs on Serial and says so" ||
    fail "backend pick: --threads 1: $(summary_key backend), '$(summary_key backend_pick)' ($(tail -n 2 "$WORK/pick.log"))"
  if [ "$(nproc)" -ge 2 ]; then
    ( unset OMP_NUM_THREADS; pick ) && [ "$(summary_key backend)" = "Serial (1 threads)" ] &&
      summary_key backend_pick | grep -q "grains per rank, below" &&
      pass "backend pick: nothing named, $(summary_key grains) grains: $(summary_key backend_pick)" ||
      fail "backend pick: nothing named: $(summary_key backend), '$(summary_key backend_pick)' ($(tail -n 2 "$WORK/pick.log"))"
  fi
else
  fail "backend pick: this build cannot run on both Serial and OpenMP ($(tail -n 2 "$WORK/pick.log"))"
fi

[ $fails -eq 0 ] && echo "all run-output checks passed" || echo "$fails run-output checks failed"
exit $((fails > 0))
