#!/usr/bin/env bash
# Installs what is missing, builds, runs the benchmarks (not part of the tests).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
install_packages
build rfdi_bench
"$BUILD/bench/rfdi_bench" "$@"
