#!/usr/bin/env bash
# Installs what is missing, builds, runs the standard Monte-Carlo sweep over the fault space
# (`rfdi sweep`: about 1200 in-process runs on every core) and prints its summary.md.
# Usage: deploy/sweep.sh [OUT_DIR] (default build/sweep): cases.csv, summary.json, summary.md.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
install_packages
build rfdi
OUT="${1:-$ROOT/build/sweep}"
LABEL="$(git -C "$ROOT" rev-parse HEAD 2>/dev/null || true)"
if [[ -n "$LABEL" && -n "$(git -C "$ROOT" status --porcelain 2>/dev/null)" ]]; then
  LABEL="$LABEL (with uncommitted changes)"
fi
"$BUILD/rfdi" sweep --cases standard --out "$OUT" --label "$LABEL"
cat "$OUT/summary.md"
echo
echo "sweep files: $OUT/cases.csv $OUT/summary.json $OUT/summary.md"
