#!/bin/bash
# make sanitize: the whole suite under ASan+UBSan (build-asan), then the parallel sampler,
# meshers and renderer tests under TSan (build-tsan). docs/testing.md says what runs and why.
#   SANITIZE_ONLY=asan|tsan    one of the two
#   ASAN_TARGETS="test_io ..." build only these test executables (and what they depend on) and run
#                              their tests (ctest -L: each test is labelled with its executable); CI's subset
#   TSAN_TARGETS="test_grid ..." the same for the TSan build (default: test_core test_grid
#                              test_mesh test_render test_determinism_cli)
#   TSAN_EXCLUDE=REGEX         TSan: leave out the tests whose names match (ctest -E); CI's subset
#   JOBS=N                     build and test parallelism
set -eu
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
JOBS=${JOBS:-$(nproc)}
ONLY=${SANITIZE_ONLY:-}
SUPP="$ROOT/tests/sanitizers"
# Options shared by both builds: no Python module (an instrumented extension needs the runtime
# preloaded into the interpreter), no benchmarks.
COMMON="-G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSDFKIT_WITH_PYTHON=OFF -DSDFKIT_BUILD_BENCH=OFF"

if [ -z "$ONLY" ] || [ "$ONLY" = asan ]; then
  B="$ROOT/build-asan"
  # shellcheck disable=SC2086
  [ -f "$B/build.ninja" ] || cmake -S "$ROOT" -B "$B" $COMMON -DSDFKIT_SANITIZE=address,undefined >/dev/null
  if [ -n "${ASAN_TARGETS:-}" ]; then
    # shellcheck disable=SC2086
    cmake --build "$B" -j "$JOBS" --target $ASAN_TARGETS   # the CLI tests depend on sdfkit themselves
  else
    cmake --build "$B" -j "$JOBS"
  fi
  # installed_package builds examples/consumer against the installed package with the normal
  # compiler flags (it would need the sanitizer runtime in its link line): the normal suite runs it.
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:suppressions=$SUPP/asan.supp"
  export LSAN_OPTIONS="suppressions=$SUPP/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$SUPP/ubsan.supp"
  pick=(-E installed_package)
  # shellcheck disable=SC2086
  [ -n "${ASAN_TARGETS:-}" ] && pick+=(-L "^($(echo $ASAN_TARGETS | tr ' ' '|'))\$")
  (cd "$B" && ctest --output-on-failure -j "$JOBS" "${pick[@]}")
fi

if [ -z "$ONLY" ] || [ "$ONLY" = tsan ]; then
  B="$ROOT/build-tsan"
  # shellcheck disable=SC2086
  [ -f "$B/build.ninja" ] || cmake -S "$ROOT" -B "$B" $COMMON -DSDFKIT_SANITIZE=thread >/dev/null
  # The parallel parts: the sampler (test_grid), the meshers (test_mesh), the renderer
  # (test_render), and the command line with 1, 2 and 8 threads (test_determinism_cli: every
  # mesher, sample and every tracer through a TSan-built sdfkit). CI's subset leaves the last out
  # (it adds the rest of the library to the build).
  TARGETS=${TSAN_TARGETS:-"test_core test_grid test_mesh test_render test_determinism_cli"}
  # shellcheck disable=SC2086
  cmake --build "$B" -j "$JOBS" --target tsan_canary $TARGETS
  # Debian's TBB and OpenVDB are not instrumented: sdfkit's loops announce their fork and join
  # edges (lib/core/parallel.h); tsan.supp covers what is left inside TBB and OpenVDB's own
  # loops. The canary first: a race in a parallel body must still be reported, the hand-off not.
  export TSAN_OPTIONS="suppressions=$SUPP/tsan.supp:halt_on_error=1:second_deadlock_stack=1:report_signal_unsafe=0"
  # shellcheck disable=SC2086
  pick=(-L "^($(echo tsan_canary $TARGETS | tr ' ' '|'))\$")
  [ -n "${TSAN_EXCLUDE:-}" ] && pick+=(-E "$TSAN_EXCLUDE")
  (cd "$B" && ctest --output-on-failure -j "$JOBS" "${pick[@]}")
fi
