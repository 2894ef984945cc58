#!/usr/bin/env bash
# Installs what is missing, builds everything, runs every test (unit, scenario, command line).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
install_packages
build
cd "$BUILD"
ctest --output-on-failure -j "$(nproc)" "$@"
