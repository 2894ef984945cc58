#!/usr/bin/env bash
# Installs what is missing, builds, and measures (on demand; not part of the tests):
#   1. the numerical core (Google Benchmark: steps per second of the whole step, one core);
#   2. the round trip of a bare Fast DDS ping-pong between two processes (p50/p99);
#   3. the lockstep step period of the whole system (p50/p99) and its ratio to that round trip;
#   4. 60 s of realtime at 1 kHz: step period (jitter) and missed deadlines.
# Options: --quick (shorter runs), --core-only. Uses DDS domain 230 (RFDI_BENCH_DOMAIN).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
QUICK=0 CORE_ONLY=0
for a in "$@"; do
  case "$a" in
    --quick) QUICK=1 ;;
    --core-only) CORE_ONLY=1 ;;
    *) echo "bench.sh: unknown option $a (expected --quick or --core-only)" >&2; exit 2 ;;
  esac
done
install_packages
build rfdi_bench rfdi_pingpong rfdi
DOMAIN="${RFDI_BENCH_DOMAIN:-230}"
OUT="$(mktemp -d /tmp/rfdi-bench-XXXXXX)"
echo "machine: $(nproc) x $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(uname -r)"

echo "== numerical core"
"$BUILD/bench/rfdi_bench" --benchmark_min_time=$((QUICK ? 1 : 3))
[[ $CORE_ONLY -eq 1 ]] && exit 0

echo "== bare Fast DDS ping-pong (two processes, deploy/dds/local.xml)"
"$BUILD/bench/rfdi_pingpong" --domain "$DOMAIN" --samples $((QUICK ? 5000 : 20000)) | tee "$OUT/pingpong.txt"

LOCK_S=$((QUICK ? 10 : 30))
echo "== lockstep, whole system, ${LOCK_S} s scenario"
"$BUILD/rfdi" run --mode lockstep --duration "$LOCK_S" --domain "$DOMAIN" --run-dir "$OUT/lockstep" \
  --report "$OUT/lockstep.json" 2> "$OUT/lockstep.err" || { cat "$OUT/lockstep.err"; exit 1; }
RT_S=$((QUICK ? 15 : 60))
echo "== realtime at 1 kHz, whole system, ${RT_S} s"
"$BUILD/rfdi" run --mode realtime --duration "$RT_S" --domain "$DOMAIN" --run-dir "$OUT/realtime" \
  --report "$OUT/realtime.json" 2> "$OUT/realtime.err" || { cat "$OUT/realtime.err"; exit 1; }

python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
pp = open(out + "/pingpong.txt").read().split()
rt_p50, rt_p99 = float(pp[pp.index("p50") + 1]), float(pp[pp.index("p99") + 1])
lk = json.load(open(out + "/lockstep.json"))["timing"]
rt = json.load(open(out + "/realtime.json"))["timing"]
lp = lk["step_period_us"]
print(f"ping-pong round trip      p50 {rt_p50:8.1f} us   p99 {rt_p99:8.1f} us")
print(f"lockstep step period      p50 {lp['p50']:8.1f} us   p99 {lp['p99']:8.1f} us   "
      f"({lk['realtime_factor']:.2f} x real time)")
print(f"ratio lockstep/round trip p50 {lp['p50'] / rt_p50:8.2f}      p99 {lp['p99'] / rt_p99:8.2f}"
      f"      (target <= 1.5)")
r = rt["step_period_us"]
steps = json.load(open(out + "/realtime.json"))["steps"]
print(f"realtime step period      p50 {r['p50']:8.1f} us   p99 {r['p99']:8.1f} us   max {r['max']:.1f} us")
print(f"realtime deadline misses  {rt['deadline_misses']} of {steps} steps"
      f" ({100.0 * rt['deadline_misses'] / steps:.2f} %)   (target 0)")
PY
echo "reports and logs: $OUT"
