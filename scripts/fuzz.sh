#!/usr/bin/env bash
# Build the libFuzzer targets (clang, -DGRASPML_FUZZ=ON) and run each for a
# bounded time on its seed corpus (tests/fuzz/corpus/<target>/). Fails on any
# crash, leak, timeout or undefined behaviour; the reproducing input is left in
# build-asan/findings/<target>/ and its path printed.
#   scripts/fuzz.sh [seconds-per-target=30] [target ...]
# Longer runs: scripts/fuzz.sh 3600 fuzz_data_grasps_h5
# Runs are deterministic (-seed=1, at most GRASPML_FUZZ_RUNS inputs, default
# 20000, from a fresh copy of the seed corpus), so CI repeats what a developer
# ran. Every target gates; targets named in GRASPML_FUZZ_NONGATING (empty by
# default) report findings without failing the run.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/setup.sh"
root="$(graspml_root)"
secs="${1:-30}"; shift || true
dir="${GRASPML_FUZZ_BUILD:-$root/build-asan}"
if [ ! -f "$dir/build.ninja" ]; then
  CC=clang CXX=clang++ cmake -S "$root" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DGRASPML_SANITIZE=ON -DGRASPML_FUZZ=ON -DGRASPML_BUILD_BENCH=OFF >&2
fi
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for f in "$root"/tests/fuzz/fuzz_*.cpp; do targets+=("$(basename "$f" .cpp)"); done
fi
built=()
# The target list is read whole first: `grep -q` on a pipe would stop early
# and, under pipefail, turn cmake's SIGPIPE into a "missing" target.
available="$(cmake --build "$dir" --target help)"
for t in "${targets[@]}"; do
  if grep -q "^$t:" <<<"$available"; then built+=("$t"); else echo "fuzz: $t not in this build (module missing), skipped" >&2; fi
done
cmake --build "$dir" -j "$(nproc)" --target "${built[@]}" >&2
fail=0
nongating="${GRASPML_FUZZ_NONGATING-}"
runs="${GRASPML_FUZZ_RUNS:-20000}"
for t in "${built[@]}"; do
  work="$dir/corpus/$t"; findings="$dir/findings/$t"
  rm -rf "$work"
  mkdir -p "$work" "$findings"
  seeds="$root/tests/fuzz/corpus/$t"
  [ -d "$seeds" ] && cp -n "$seeds"/* "$work"/ 2>/dev/null || true
  echo "fuzz: $t for ${secs}s" >&2
  if ! ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1" \
       LSAN_OPTIONS="suppressions=$root/tests/sanitizer/lsan.supp:print_suppressions=0" \
       "$dir/tests/fuzz/$t" -seed=1 -runs="$runs" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 \
       -artifact_prefix="$findings/" -print_final_stats=1 "$work" > "$dir/$t.log" 2>&1; then
    echo "fuzz: $t FAILED; see $dir/$t.log; reproducer(s):" >&2
    ls "$findings" >&2
    tail -40 "$dir/$t.log" >&2
    if [[ " $nongating " == *" $t "* ]]; then
      echo "fuzz: $t is non-gating (GRASPML_FUZZ_NONGATING)" >&2
    else
      fail=1
    fi
  else
    grep -E "stat::number_of_executed_units|cov:" "$dir/$t.log" | tail -2 >&2 || true
  fi
done
exit $fail
