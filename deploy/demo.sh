#!/usr/bin/env bash
# Installs what is missing, builds, runs the seed's three experiments on the distributed system
# (`rfdi run`: the six services over Fast DDS, lockstep) and prints a summary table; the reports
# land in out/, the services' logs in out/run-<scenario>/. Pass --mode realtime to pace at 1 kHz.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
install_packages
build rfdi
mkdir -p "$ROOT/out"
for s in paper_free_swinging paper_ramp paper_saturated; do
  "$BUILD/rfdi" run --config "$ROOT/deploy/scenarios/$s.pbtxt" --domain "${RFDI_DOMAIN:-42}" \
    --run-dir "$ROOT/out/run-$s" --report "$ROOT/out/$s.json" "$@" 2> "$ROOT/out/run-$s.err" ||
    { tail -20 "$ROOT/out/run-$s.err"; exit 1; }
  tail -1 "$ROOT/out/run-$s.err"
done
"$BUILD/rfdi" summary "$ROOT"/out/paper_*.json
