#!/usr/bin/env bash
# Installs what is missing, builds, runs the seed's three experiments on the distributed system
# (`rfdi run`: the six services over Fast DDS, lockstep) and prints a summary table; the reports
# land in out/, the services' logs in out/run-<scenario>/, the recordings in out/<scenario>.mcap
# and their figures (`rfdi figures`) in out/figures-<scenario>/index.html. Pass --mode realtime
# to pace at 1 kHz.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
install_packages
build rfdi
mkdir -p "$ROOT/out"
for s in paper_free_swinging paper_ramp paper_saturated; do
  "$BUILD/rfdi" run --config "$ROOT/deploy/scenarios/$s.pbtxt" --domain "${RFDI_DOMAIN:-42}" \
    --run-dir "$ROOT/out/run-$s" --report "$ROOT/out/$s.json" --record "$ROOT/out/$s.mcap" "$@" \
    2> "$ROOT/out/run-$s.err" || { tail -20 "$ROOT/out/run-$s.err"; exit 1; }
  tail -1 "$ROOT/out/run-$s.err"
  "$BUILD/rfdi" figures "$ROOT/out/$s.mcap" --out "$ROOT/out/figures-$s" > /dev/null
done
"$BUILD/rfdi" summary "$ROOT"/out/paper_*.json
echo "figures (PNG, SVG, data and gnuplot scripts; open index.html):"
for s in paper_free_swinging paper_ramp paper_saturated; do echo "  $ROOT/out/figures-$s/index.html"; done
