#!/usr/bin/env bash
# On demand, not in the tests: kills each service N times (default 50) mid-run, each time in a
# fresh realtime run (the system test KilledService, run N times per service), and prints per
# service how often the critical alert came within 100 ms, the arm was at rest within 100 ms and
# the trace went on to the plant's last step.
#   ./deploy/kill-soak.sh [N] [SERVICE...]
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
N="${1:-50}"
shift || true
SERVICES=("$@")
((${#SERVICES[@]})) || SERVICES=(plant controller detector identifier supervisor)
install_packages
build system_test rfdi rfdi_rogue
cd "$ROOT"
index() { case "$1" in plant) echo 0;; controller) echo 1;; detector) echo 2;; identifier) echo 3;; supervisor) echo 4;; *) echo "unknown service $1" >&2; exit 2;; esac; }
printf "%-11s %6s %12s %12s %15s %8s\n" service runs "alert<=100ms" "rest<=100ms" "trace-complete" "passed"
for s in "${SERVICES[@]}"; do
  i=$(index "$s")
  log="$BUILD/kill-soak-$s.log"
  RFDI_BIN="$BUILD/rfdi" "$BUILD/tests/system_test" \
    --gtest_filter="EachService/KilledService.CriticalAlertAndTheArmStopsWithin100ms/$i" \
    --gtest_repeat="$N" >"$log" 2>&1 || true
  awk -v s="$s" -v n="$N" '
    /^SOAK / {
      runs++
      for (f = 2; f <= NF; f++) { split($f, kv, "="); v[kv[1]] = kv[2] }
      if (v["alert_ms"] <= 100) alert++
      if (s == "plant") { rest = "-"; trace = "-" }
      else {
        if (v["rest_ms"] <= 100) rest++
        if (v["trace_complete"] == 1) trace++
      }
    }
    /^\[       OK \]/ { ok++ }
    END {
      printf "%-11s %6d %12s %12s %15s %8s\n", s, n, (alert+0) "/" n,
             (s == "plant" ? "-" : (rest+0) "/" n), (s == "plant" ? "-" : (trace+0) "/" n), (ok+0) "/" n
    }' "$log"
done
echo "logs: $BUILD/kill-soak-*.log"
