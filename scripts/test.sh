#!/usr/bin/env bash
# The test command: install what is missing (apt-get), build Release, run the
# whole test suite through ctest; then the hardening passes (issue 13): the
# unit tests and the CLI tests again under AddressSanitizer + UBSan, and every
# libFuzzer target for a bounded time; and the quick thesis reproduction
# (issue 12), which must produce its report with every table and plot.
#   scripts/test.sh            everything (what CI runs)
#   scripts/test.sh --fast     Release build and tests only
#   GRASPML_FUZZ_SECONDS=N     time per fuzz target (default 30)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/setup.sh"
root="$(graspml_root)"
cd "$root"
fast=0
[ "${1:-}" = "--fast" ] && fast=1

graspml_install_packages
jobs="$(nproc)"

echo "== Release build" >&2
graspml_build "$root/build"
echo "== Tests (Release)" >&2
ctest --test-dir "$root/build" --output-on-failure -j "$jobs" --timeout 900

if [ "$fast" = 1 ]; then exit 0; fi

echo "== Thesis reproduction, quick version (scripts/reproduce-thesis.sh --quick)" >&2
rm -rf "$root/build/reproduce-quick"
GRASPML_SKIP_BUILD=1 "$here/reproduce-thesis.sh" --quick --out "$root/build/reproduce-quick"

echo "== AddressSanitizer + UndefinedBehaviorSanitizer build (clang, also builds the fuzz targets)" >&2
# One instrumented build serves the sanitizer test pass and the fuzz pass.
CC=clang CXX=clang++ graspml_build "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DGRASPML_SANITIZE=ON -DGRASPML_FUZZ=ON -DGRASPML_BUILD_BENCH=OFF
echo "== Tests under sanitizers (unit + CLI)" >&2
# detect_leaks stays on; libhdf5/libopencv keep a few process-lifetime
# allocations, which tests/sanitizer/lsan.supp lists by library.
ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1" \
LSAN_OPTIONS="suppressions=$root/tests/sanitizer/lsan.supp:print_suppressions=0" \
UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" GRASPML_KILL_POINTS=40 \
  ctest --test-dir "$root/build-asan" --output-on-failure -j "$jobs" --timeout 1800 -LE "no-sanitizer"

echo "== Fuzz targets (libFuzzer, ${GRASPML_FUZZ_SECONDS:-30} s each)" >&2
GRASPML_FUZZ_BUILD="$root/build-asan" "$here/fuzz.sh" "${GRASPML_FUZZ_SECONDS:-30}"
