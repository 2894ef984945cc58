#!/usr/bin/env bash
# The default profile's transports, chosen by measurement (on demand; not part of the tests):
# deploy/dds/local.xml as shipped (shared memory + UDPv4, so outside DDS tools can attach) against
# the same profile with shared memory only, back to back, ROUNDS times each, alternating:
#   the bare ping-pong round trip (p50/p99), the lockstep step period (p50) and CPU per step,
#   and 20 s of realtime at 1 kHz (deadline misses, CPU per step).
# ./deploy/profile-compare.sh [ROUNDS]   (default 3; uses DDS domain 229)
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
ROUNDS="${1:-3}"
install_packages
build rfdi_pingpong rfdi
DOMAIN=229
OUT="$(mktemp -d /tmp/rfdi-profiles-XXXXXX)"
cp "$ROOT/deploy/dds/local.xml" "$OUT/shm+udp.xml"
sed 's|<transport_id>rfdi_shm</transport_id><transport_id>rfdi_udp</transport_id>|<transport_id>rfdi_shm</transport_id>|' \
  "$ROOT/deploy/dds/local.xml" > "$OUT/shm.xml"
grep -q '<userTransports><transport_id>rfdi_shm</transport_id></userTransports>' "$OUT/shm.xml" ||
  { echo "profile-compare.sh: could not make the shared-memory-only profile" >&2; exit 1; }
echo "machine: $(nproc) x $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(uname -r)"
for ((i = 1; i <= ROUNDS; i++)); do
  for p in shm shm+udp; do
    d="$OUT/$p.$i"
    mkdir -p "$d"
    "$BUILD/bench/rfdi_pingpong" --domain "$DOMAIN" --profile "$OUT/$p.xml" --samples 5000 > "$d/pingpong.txt"
    "$BUILD/rfdi" run --mode lockstep --duration 10 --domain "$DOMAIN" --profile "$OUT/$p.xml" \
      --run-dir "$d/lockstep" --report "$d/lockstep.json" 2> "$d/lockstep.err" || { cat "$d/lockstep.err"; exit 1; }
    "$BUILD/rfdi" run --mode realtime --duration 20 --domain "$DOMAIN" --profile "$OUT/$p.xml" \
      --run-dir "$d/realtime" --report "$d/realtime.json" 2> "$d/realtime.err" || { cat "$d/realtime.err"; exit 1; }
    echo "round $i: $p done"
  done
done
python3 - "$OUT" "$ROUNDS" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def cpu(err, steps):
    for line in open(err):
        if "CPU time (s):" in line:
            v = line.split("CPU time (s):")[1].split()
            return 1e6 * sum(float(x) for x in v[1::2]) / steps
    return float("nan")
print(f"{'profile':9} {'round trip p50/p99 us':>22} {'lockstep p50 us':>16} {'lockstep CPU us/step':>21}"
      f" {'realtime misses':>16} {'realtime CPU us/step':>21}")
for p in ("shm", "shm+udp"):
    rows = []
    for i in range(1, rounds + 1):
        d = f"{out}/{p}.{i}"
        pp = open(d + "/pingpong.txt").read().split()
        lk, rt = json.load(open(d + "/lockstep.json")), json.load(open(d + "/realtime.json"))
        rows.append((float(pp[pp.index("p50") + 1]), float(pp[pp.index("p99") + 1]),
                     lk["timing"]["step_period_us"]["p50"], cpu(d + "/lockstep.err", lk["steps"]),
                     rt["timing"]["deadline_misses"], cpu(d + "/realtime.err", rt["steps"])))
    med = [statistics.median(c) for c in zip(*rows)]
    print(f"{p:9} {med[0]:10.1f} / {med[1]:9.1f} {med[2]:16.1f} {med[3]:21.0f} {med[4]:16.0f} {med[5]:21.0f}"
          f"   (medians of {rounds})")
PY
