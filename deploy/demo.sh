#!/usr/bin/env bash
# Installs what is missing, builds, runs the seed's three experiments through `rfdi sim` and prints
# a summary table; the reports land in out/.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
install_packages
build rfdi
mkdir -p "$ROOT/out"
for s in paper_free_swinging paper_ramp paper_saturated; do
  "$BUILD/rfdi" sim --config "$ROOT/deploy/scenarios/$s.pbtxt" --report "$ROOT/out/$s.json"
done
"$BUILD/rfdi" summary "$ROOT"/out/paper_*.json
