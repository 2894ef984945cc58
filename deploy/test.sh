#!/usr/bin/env bash
# Installs what is missing, builds everything, runs every test (unit, scenario, command line, and
# the system tests, which start the real services over Fast DDS one test at a time).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
install_packages
build
cd "$BUILD"
ctest --output-on-failure -j "$(nproc)" "$@"
