#!/usr/bin/env bash
# Install the build tree into a temporary prefix, build tests/consumer against it with
# find_package(quadgrasp), run it. Usage: run_consumer_test.sh BUILD_DIR
set -euo pipefail
build="$1"
here="$(cd "$(dirname "$0")" && pwd)"
tmp="$(mktemp -d /tmp/qg_consumer.XXXXXX)"
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
test -f "$tmp/prefix/lib/cmake/quadgrasp/quadgrasp-config.cmake" || { echo "no package config installed"; exit 1; }
test -x "$tmp/prefix/bin/quadgrasp_planner" || { echo "no daemon installed"; exit 1; }
cmake -S "$here" -B "$tmp/build" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$tmp/build" -j2 >/dev/null
"$tmp/build/consumer"
# The installed daemon finds the installed plugin beside it (../lib) and refuses bad options.
"$tmp/prefix/bin/quadgrasp_planner" --help | grep -q -- '--plugin PATH'
set +e
"$tmp/prefix/bin/quadgrasp_planner" --lcm-url memq:// --plugin /nonexistent.so 2>"$tmp/err"; rc=$?
set -e
test "$rc" = 3 || { echo "daemon with a missing plugin: exit $rc, expected 3"; exit 1; }
grep -q 'cannot load plugin' "$tmp/err"
echo "consumer test: ok"
