#!/usr/bin/env bash
# Installs what is missing, builds, and measures (on demand; not part of the tests):
#   1. the numerical core (Google Benchmark: steps per second of the whole step, one core);
#   2. the round trip of a bare Fast DDS ping-pong between two processes (p50/p99), answering
#      through a wait set and in the receive thread (as the controller does);
#   3. the lockstep step period of the whole system (p50/p99) and its ratio to those round trips;
#   4. what the machine allows a 1 kHz loop without DDS (rfdi_timer_floor: a sleeping loop's late
#      wake-ups under the loop's own scheduling and in the normal class, a spinning thread's gaps);
#   5. 60 s of realtime at 1 kHz: step period (jitter) and missed deadlines, against the floor of 4;
#   6. every service's CPU time per step and memory (RSS and PSS, read half-way through a run);
# and prints the table of the README's "Speed and memory" with each row's target.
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
build rfdi_bench rfdi_pingpong rfdi_timer_floor rfdi
DOMAIN="${RFDI_BENCH_DOMAIN:-230}"
OUT="$(mktemp -d /tmp/rfdi-bench-XXXXXX)"
echo "machine: $(nproc) x $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(uname -r)"

echo "== numerical core"
"$BUILD/bench/rfdi_bench" --benchmark_min_time=$((QUICK ? 1 : 3)) \
  --benchmark_out="$OUT/core.json" --benchmark_out_format=json
[[ $CORE_ONLY -eq 1 ]] && exit 0

echo "== bare Fast DDS ping-pong (two processes, deploy/dds/local.xml)"
"$BUILD/bench/rfdi_pingpong" --domain "$DOMAIN" --samples $((QUICK ? 5000 : 20000)) | tee "$OUT/pingpong.txt"
"$BUILD/bench/rfdi_pingpong" --domain "$DOMAIN" --samples $((QUICK ? 5000 : 20000)) --listener | tee "$OUT/pingpong_listener.txt"

LOCK_S=$((QUICK ? 10 : 30))
echo "== lockstep, whole system, ${LOCK_S} s scenario"
"$BUILD/rfdi" run --mode lockstep --duration "$LOCK_S" --domain "$DOMAIN" --run-dir "$OUT/lockstep" \
  --report "$OUT/lockstep.json" 2> "$OUT/lockstep.err" || { cat "$OUT/lockstep.err"; exit 1; }
RT_S=$((QUICK ? 15 : 60))
echo "== the machine's own floor for a 1 kHz loop, no DDS, ${RT_S} s each"
# At SCHED_FIFO 80 with memory locked (what realtime { } of the defaults gives the loop's plant
# and controller) and in the normal class (what the second realtime run below, policy "other",
# gives them), on the loop's CPU (realtime { cpus }: 1) where the machine has one.
PIN=()
[[ $(nproc) -ge 2 ]] && PIN=(taskset -c 1)
"${PIN[@]}" "$BUILD/bench/rfdi_timer_floor" --seconds "$RT_S" --fifo 80 --lock-memory | tee "$OUT/floor.txt"
"${PIN[@]}" "$BUILD/bench/rfdi_timer_floor" --seconds "$RT_S" | tee "$OUT/floor_normal.txt"

# rfdi run in the background, each service's memory read from /proc half-way through (RSS, and
# PSS: shared pages divided among the processes that map them).
run_sampled() {  # NAME ARGS...
  local name="$1"; shift
  "$BUILD/rfdi" run --duration "$RT_S" --domain "$DOMAIN" --run-dir "$OUT/$name" \
    --report "$OUT/$name.json" "$@" 2> "$OUT/$name.err" &
  local pid=$!
  sleep $((RT_S / 2 + 2))
  for c in $(pgrep -P "$pid"); do
    local comm; comm="$(cat "/proc/$c/comm" 2>/dev/null)" || continue
    [[ "$comm" == rfdi-* ]] || continue
    echo "${comm#rfdi-} $(awk '/^Rss:/{r=$2} /^Pss:/{p=$2} END{print r, p}' "/proc/$c/smaps_rollup")"
  done > "$OUT/$name.memory"
  wait "$pid" || { cat "$OUT/$name.err"; exit 1; }
}
echo "== realtime at 1 kHz, whole system, ${RT_S} s"
run_sampled realtime --mode realtime
echo "== realtime at 1 kHz, every service in the normal class (realtime.policy=other), ${RT_S} s"
run_sampled realtime_other --mode realtime --set realtime.policy=other --set realtime.lock_memory=false

python3 "$ROOT/deploy/bench_summary.py" "$OUT" "$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)"
echo "reports and logs: $OUT"
