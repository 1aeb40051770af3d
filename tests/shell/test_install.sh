#!/bin/sh
# `cmake --install` places a working taskphase under a prefix: the installed binary finds its
# scripts by name from any directory (and their lib/ modules), prints its release, and names the
# directories it searched when a script is found nowhere; the build's own binary finds the source
# tree's scripts by name too.
# usage: test_install.sh TASKPHASE BUILD_DIR
set -eu
TP=$1
BUILD=$2
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
fail() { echo "FAIL: $*"; echo "0 passed, 1 failed"; exit 1; }
cmake --install "$BUILD" --prefix "$DIR/prefix" > "$DIR/install.log" 2>&1 || fail "install: $(tail -n 3 "$DIR/install.log")"
BIN=$DIR/prefix/bin/taskphase
[ -x "$BIN" ] || fail "no $BIN"
[ -f "$DIR/prefix/share/taskphase/scripts/lib/experiment.lua" ] || fail "scripts/lib not installed"
[ -f "$DIR/prefix/share/doc/taskphase/LICENSE" ] || fail "LICENSE not installed"
# The Python package, where it was built (not under the sanitizers).
for pkg in "$DIR"/prefix/lib/python3*/dist-packages/taskphase; do
  [ -d "$pkg" ] || continue
  PYTHONPATH=$(dirname "$pkg") /usr/bin/python3 -c "import taskphase; e = taskphase.make_vec('tank', num_envs=2); print(e.reset()[0].shape)" \
    > "$DIR/py.log" 2>&1 || fail "installed Python package: $(cat "$DIR/py.log")"
  grep -q "(2, 136)" "$DIR/py.log" || fail "installed Python package: $(cat "$DIR/py.log")"
done
mkdir "$DIR/elsewhere"
cd "$DIR/elsewhere"
"$BIN" --version | grep -q "^taskphase 0\.[0-9]*\.[0-9]* (commit " || fail "version: $("$BIN" --version)"
# By name, from a directory without scripts: the installed copy resolves the preset.
"$BIN" run temporal domain=tank preset=quick config=show > show.log 2>&1 || fail "run temporal: $(cat show.log)"
grep -q '"method": "temporal"' show.log || fail "no resolved config: $(cat show.log)"
grep -q '"n": 16' show.log || fail "not the quick preset: $(cat show.log)"
"$BIN" run ppo.lua config=help > help.log 2>&1 || fail "run ppo.lua: $(cat help.log)"
# A name found nowhere: exit status 2 and the searched directories, the installed one first.
if "$BIN" run no_such_script > miss.log 2>&1; then fail "a missing script ran"; fi
grep -q "no script 'no_such_script'" miss.log || fail "message: $(cat miss.log)"
grep -q "$DIR/prefix/share/taskphase/scripts" miss.log || fail "searched dirs: $(cat miss.log)"
# The build's binary finds the source tree's scripts by name.
"$TP" run temporal domain=tank config=show > build.log 2>&1 || fail "build binary by name: $(cat build.log)"
grep -q '"domain": "tank"' build.log || fail "build binary config: $(cat build.log)"
[ -z "$(ls)" ] || [ "$(ls)" = "$(printf 'build.log\nhelp.log\nmiss.log\nshow.log')" ] || fail "files left behind: $(ls)"
echo "7 passed, 0 failed"
