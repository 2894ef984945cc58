#!/usr/bin/env bash
# Installs the independent MCAP reader (check_recording.mjs and the npm packages of
# package-lock.json, with npm ci) into DEST, a directory of the build tree: the ctest fixture
# mcap_reader runs it before the recording tests. node_modules is never in the source tree.
# The packages are installed again only when package-lock.json changed.
set -euo pipefail
SRC="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
DEST="${1:?usage: install.sh DEST}"
for tool in node npm; do
  if ! command -v "$tool" >/dev/null; then
    echo "install.sh: $tool not found: the recording tests need Node.js 20 and npm" >&2
    exit 1
  fi
done
mkdir -p "$DEST"
cp "$SRC/package.json" "$SRC/package-lock.json" "$SRC/check_recording.mjs" "$DEST/"
stamp="$DEST/node_modules/.rfdi-package-lock.json"
if [[ -f "$stamp" ]] && cmp -s "$stamp" "$SRC/package-lock.json"; then
  echo "install.sh: the reader's packages are installed in $DEST"
  exit 0
fi
(cd "$DEST" && npm ci --no-audit --no-fund --loglevel=error)
cp "$SRC/package-lock.json" "$stamp"
echo "install.sh: installed $(cd "$DEST" && node -e 'const p=require("./package-lock.json").packages; console.log(Object.keys(p).filter(k=>k).map(k=>k.replace(/^node_modules\//,"")+"@"+p[k].version).join(" "))')"
