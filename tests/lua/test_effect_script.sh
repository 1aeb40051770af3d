#!/bin/sh
# scripts/effect.lua: per-experiment mean ± σ of each run's last value and the difference of two
# experiments with its standard error and Welch interval, checked against hand-computed numbers;
# bad arguments named.
# usage: test_effect_script.sh TASKPHASE REPO
set -eu
TP=$1
REPO=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
# guide: last values 5, 6 (and a run without the metric); noguide: 1, 2. Earlier iterations must
# not count.
cat > "$DIR/mk.lua" <<'LUA'
local db = taskphase.store.open(arg.db)
local function mk(exp, values)
  for i, v in ipairs(values) do
    local run = db:new_run{name = exp .. i, domain = 'tank', algorithm = 'temporal', seed = i, experiment = exp}
    if v then run:log(0, {score = -100}) run:log(5, {score = v}) else run:log(0, {other = 1}) end
    run:finish()
  end
end
mk('guide', {5, 6, false})
mk('noguide', {1, 2})
LUA
"$TP" run "$DIR/mk.lua" db="$DIR/e.db" > "$DIR/mk.log" 2>&1 || fail "fixture: $(cat "$DIR/mk.log")"
E="$REPO/scripts/effect.lua"
"$TP" run "$E" db="$DIR/e.db" experiments=guide,noguide metrics=score > "$DIR/o.log" 2>&1 || fail "effect: $(cat "$DIR/o.log")"
grep -q "^guide .* +5.500 ± 0.707 (2/3)$" "$DIR/o.log" || fail "guide row: $(cat "$DIR/o.log")"
grep -q "^noguide .* +1.500 ± 0.707 (2/2)$" "$DIR/o.log" || fail "noguide row: $(cat "$DIR/o.log")"
# 4 ± sqrt(0.5/2 + 0.5/2) = 0.707; Welch df 2, t 4.303: [+0.957, +7.043]
grep -q "^  score  *+4.000 ± 0.707  \[+0.957, +7.043\]  (df 2.0)$" "$DIR/o.log" || fail "effect line: $(cat "$DIR/o.log")"
"$TP" run "$E" db="$DIR/e.db" experiments=guide,noguide metrics=score effect=noguide-guide > "$DIR/o2.log" 2>&1 || fail "effect=: $(cat "$DIR/o2.log")"
grep -q "^  score  *-4.000 ± 0.707" "$DIR/o2.log" || fail "effect=noguide-guide: $(cat "$DIR/o2.log")"
for bad in "experiments=guide,none:no experiment named 'none'" "experiments=guide,noguide effect=a-b:must be A-B" "budget=3:unknown argument 'budget'" "experiments=,:experiments needs at least one name"; do
  args=${bad%%:*}; msg=${bad#*:}
  # shellcheck disable=SC2086
  if "$TP" run "$E" db="$DIR/e.db" $args > "$DIR/bad.log" 2>&1; then fail "$args accepted"; fi
  grep -q "$msg" "$DIR/bad.log" || fail "$args: $(cat "$DIR/bad.log")"
done
echo "1 passed, 0 failed"
