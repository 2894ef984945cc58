#!/usr/bin/env bash
# Installs what is missing, builds, and measures (on demand; not part of the tests):
#   1. the numerical core (Google Benchmark: steps per second of the whole step, one core);
#   2. the round trip of a bare Fast DDS ping-pong between two processes (p50/p99), answering
#      through a wait set and in the receive thread (as the controller does);
#   3. the lockstep step period of the whole system (p50/p99) and its ratio to those round trips;
#   4. what the machine allows a 1 kHz loop without DDS (rfdi_timer_floor: a sleeping loop's late
#      wake-ups under the loop's own scheduling and in the normal class, a spinning thread's gaps);
#   5. 60 s of realtime at 1 kHz: step period (jitter) and missed deadlines.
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
"$BUILD/bench/rfdi_bench" --benchmark_min_time=$((QUICK ? 1 : 3))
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
# At SCHED_FIFO 80 with memory locked (what realtime { } of the defaults gives every service)
# and in the normal class (what the second realtime run below, policy "other", gives them).
"$BUILD/bench/rfdi_timer_floor" --seconds "$RT_S" --fifo 80 --lock-memory | tee "$OUT/floor.txt"
"$BUILD/bench/rfdi_timer_floor" --seconds "$RT_S" | tee "$OUT/floor_normal.txt"
echo "== realtime at 1 kHz, whole system, ${RT_S} s"
"$BUILD/rfdi" run --mode realtime --duration "$RT_S" --domain "$DOMAIN" --run-dir "$OUT/realtime" \
  --report "$OUT/realtime.json" 2> "$OUT/realtime.err" || { cat "$OUT/realtime.err"; exit 1; }
echo "== realtime at 1 kHz, every service in the normal class (realtime.policy=other), ${RT_S} s"
"$BUILD/rfdi" run --mode realtime --duration "$RT_S" --domain "$DOMAIN" --run-dir "$OUT/realtime_other" \
  --report "$OUT/realtime_other.json" --set realtime.policy=other --set realtime.lock_memory=false \
  2> "$OUT/realtime_other.err" || { cat "$OUT/realtime_other.err"; exit 1; }

python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
def round_trip(name):
    pp = open(out + "/" + name).read().split()
    return float(pp[pp.index("p50") + 1]), float(pp[pp.index("p99") + 1])
rt_p50, rt_p99 = round_trip("pingpong.txt")
li_p50, li_p99 = round_trip("pingpong_listener.txt")
lk = json.load(open(out + "/lockstep.json"))["timing"]
rt = json.load(open(out + "/realtime.json"))["timing"]
lp = lk["step_period_us"]
print(f"ping-pong round trip      p50 {rt_p50:8.1f} us   p99 {rt_p99:8.1f} us   (wait set)")
print(f"                          p50 {li_p50:8.1f} us   p99 {li_p99:8.1f} us   (receive thread)")
print(f"lockstep step period      p50 {lp['p50']:8.1f} us   p99 {lp['p99']:8.1f} us   "
      f"({lk['realtime_factor']:.2f} x real time)")
print(f"ratio lockstep/round trip p50 {lp['p50'] / rt_p50:8.2f}      p99 {lp['p99'] / rt_p99:8.2f}"
      f"      (wait set; target <= 1.5)")
print(f"                          p50 {lp['p50'] / li_p50:8.2f}      p99 {lp['p99'] / li_p99:8.2f}"
      f"      (receive thread; target <= 1.5)")
r = rt["step_period_us"]
steps = json.load(open(out + "/realtime.json"))["steps"]
print(f"realtime step period      p50 {r['p50']:8.1f} us   p99 {r['p99']:8.1f} us   max {r['max']:.1f} us")
print(f"realtime deadline misses  {rt['deadline_misses']} of {steps} steps"
      f" ({100.0 * rt['deadline_misses'] / steps:.2f} %)   (target 0)")
for line in open(out + "/realtime/plant.log"):
    if "realtime scheduling:" in line or "realtime: not permitted" in line:
        print("  (the run above: " + json.loads(line)["msg"] + ")")
for name, label in (("floor.txt", "machine floor (SCHED_FIFO 80)"), ("floor_normal.txt", "machine floor (normal class)")):
    for line in open(out + "/" + name):
        print(label + ": " + line.strip())
f = json.load(open(out + "/realtime_other.json"))
ft = f["timing"]
print(f"realtime, normal class    p50 {ft['step_period_us']['p50']:8.1f} us   p99 {ft['step_period_us']['p99']:8.1f} us   "
      f"max {ft['step_period_us']['max']:.1f} us; deadline misses {ft['deadline_misses']} of {f['steps']} steps")
def cpu_per_step(name, steps):
    for line in open(out + "/" + name):
        if "CPU time (s):" in line:
            v = line.split("CPU time (s):")[1].split()
            total = sum(float(x) for x in v[1::2])
            return f"{1e6 * total / steps:.0f} us per step (" + ", ".join(
                f"{n} {1e6 * float(x) / steps:.0f}" for n, x in zip(v[0::2], v[1::2])) + ")"
    return "not printed"
print("services' CPU, lockstep: " + cpu_per_step("lockstep.err", json.load(open(out + "/lockstep.json"))["steps"]))
print("services' CPU, realtime: " + cpu_per_step("realtime.err", steps))
PY
echo "reports and logs: $OUT"
