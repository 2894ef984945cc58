#!/usr/bin/env bash
# Installs a Node test program of tests/ (SRC: its .mjs files and the npm packages of its
# package-lock.json, with npm ci) into DEST, a directory of the build tree: ctest fixtures run it
# before the tests that need it (tests/mcap-reader: the independent MCAP reader; tests/browser:
# the browser test of rfdi console). node_modules is never in the source tree. The packages are
# installed again only when package-lock.json changed.
set -euo pipefail
SRC="$(cd "${1:?usage: npm_install.sh SRC DEST}" && pwd)"
DEST="${2:?usage: npm_install.sh SRC DEST}"
for tool in node npm; do
  if ! command -v "$tool" >/dev/null; then
    echo "npm_install.sh: $tool not found: the tests of $SRC need Node.js 20 and npm" >&2
    exit 1
  fi
done
mkdir -p "$DEST"
cp "$SRC/package.json" "$SRC/package-lock.json" "$SRC"/*.mjs "$DEST/"
stamp="$DEST/node_modules/.rfdi-package-lock.json"
if [[ -f "$stamp" ]] && cmp -s "$stamp" "$SRC/package-lock.json"; then
  echo "npm_install.sh: the packages of $SRC are installed in $DEST"
  exit 0
fi
(cd "$DEST" && npm ci --no-audit --no-fund --loglevel=error)
cp "$SRC/package-lock.json" "$stamp"
echo "npm_install.sh: installed $(cd "$DEST" && node -e 'const p=require("./package-lock.json").packages; console.log(Object.keys(p).filter(k=>k).map(k=>k.replace(/^node_modules\//,"")+"@"+p[k].version).join(" "))')"
