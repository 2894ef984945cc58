#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz/) with clang, coverage, AddressSanitizer and
# UndefinedBehaviorSanitizer, and runs each for RUNS inputs (default 1000000) from its committed
# seeds (tests/fuzz/corpus/NAME/) with a fixed seed, so a pass is repeatable. Prints per harness
# the inputs run, the time and the crashes (an input that crashed is saved in the build's
# crashes/ directory, named in the output); exits 1 if any harness crashed.
#   ./deploy/fuzz.sh [--no-build] [--build-only] [RUNS] [NAME...]
# RFDI_FUZZ_BUILD_DIR: the fuzz build (default build-fuzz of the source tree).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
FUZZ_BUILD="${RFDI_FUZZ_BUILD_DIR:-$ROOT/build-fuzz}"

do_build=1
run=1
runs=1000000
names=()
for a in "$@"; do
  case "$a" in
    --no-build) do_build=0 ;;
    --build-only) run=0 ;;
    [0-9]*) runs="$a" ;;
    *) names+=("$a") ;;
  esac
done
if ((${#names[@]} == 0)); then
  # The list of tests/fuzz/harnesses.cmake.
  read -r -a names <<<"$(sed -n 's/^set(RFDI_FUZZ_HARNESSES \(.*\))$/\1/p' "$ROOT/tests/fuzz/harnesses.cmake")"
fi

if ((do_build)); then
  install_packages
  cmake -S "$ROOT" -B "$FUZZ_BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
        -DRFDI_FUZZ=ON >/dev/null
  cmake --build "$FUZZ_BUILD" -j "$(nproc)" --target "${names[@]/#/fuzz_}"
fi
((run)) || exit 0

failed=0
printf '%-16s %10s %9s %8s\n' harness inputs seconds crashes
for name in "${names[@]}"; do
  bin="$FUZZ_BUILD/tests/fuzz/fuzz_$name"
  if [[ ! -x "$bin" ]]; then
    echo "$name: $bin is not built" >&2
    failed=1
    continue
  fi
  # New inputs go to a scratch corpus, emptied first: the committed seeds stay as they are and a
  # pass depends only on them, the seed and the code.
  work="$FUZZ_BUILD/corpus/$name"
  crashes="$FUZZ_BUILD/crashes/$name"
  log="$FUZZ_BUILD/logs/$name.log"
  rm -rf "$work"
  mkdir -p "$work" "$crashes" "$(dirname "$log")"
  start=$(date +%s%N)
  status=0
  "$bin" -runs="$runs" -seed=1 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
         -artifact_prefix="$crashes/" "$work" "$ROOT/tests/fuzz/corpus/$name" >"$log" 2>&1 || status=$?
  end=$(date +%s%N)
  inputs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  n_crash=0
  if ((status != 0)); then
    n_crash=1
    failed=1
  fi
  printf '%-16s %10s %9.1f %8d\n' "$name" "${inputs:-?}" "$(awk -v ns=$((end - start)) 'BEGIN { print ns / 1e9 }')" "$n_crash"
  if ((status != 0)); then
    grep -m1 -E '^==[0-9]+==ERROR|^SUMMARY|deadly signal|uncaught|breaks:' "$log" | sed 's/^/    /' || true
    grep -m1 'Test unit written to' "$log" | sed 's/^/    /' || true
    echo "    log: $log"
  fi
done
exit "$failed"
