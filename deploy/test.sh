#!/usr/bin/env bash
# Installs what is missing, builds everything, runs every test (unit, scenario, command line, and
# the system tests, which start the real services over Fast DDS one test at a time).
#
# ./deploy/test.sh --sanitize [ctest args]: the same, built with AddressSanitizer and
# UndefinedBehaviorSanitizer in build-sanitize/ (or $RFDI_BUILD_DIR). Any report of either, a
# leak at exit included, ends the process that made it with a failure and so fails its test; the
# options are in the environment, which the services `rfdi run` starts inherit. Fast DDS's own
# mismatched delete in its endpoints' destructors is let through (deploy/sanitize/).
# RFDI_SANITIZED=1 tells the tests that time bounds meant for the plain build are not met as such.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
if [[ "${1:-}" == --sanitize ]]; then
  shift
  RFDI_SANITIZE=ON
  BUILD="${RFDI_BUILD_DIR:-$ROOT/build-sanitize}"
  export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1"
  ASAN_OPTIONS+=":check_initialization_order=1:strict_init_order=1:detect_stack_use_after_return=1"
  export UBSAN_OPTIONS="halt_on_error=1:abort_on_error=0:print_stacktrace=1"
  export RFDI_SANITIZED=1
fi
install_packages
build
cd "$BUILD"
if [[ "${RFDI_SANITIZE:-OFF}" == ON ]]; then
  # The sanitizers look for memory and undefined-behaviour errors in every path; repeating a path
  # finds nothing new. Left to the plain suite: the small and the standard sweep (the determinism test runs
  # the same code), the fault-free scenario over ten seeds, two of the three lockstep scenarios
  # (the one that applies responses stays), the run through a discovery server (the services' code
  # is that of the other runs; the server is Fast DDS's), and the plant's accuracy against a fine
  # step (plant_test runs the same integrator). Not built here at all (tests/CMakeLists.txt says
  # why): the several-hosts, DDS Security, outside-tool, recording, browser and fuzz suites.
  ctest --output-on-failure -j "$(nproc)" \
    -E 'SmallSweep|StandardSweep|FaultFree.NoDetectionForSeedsOneToTen|LockstepMatchesSim.*paper_|DiscoveryServerRunMatchesSim|^plant_accuracy_test\.' "$@"
else
  ctest --output-on-failure -j "$(nproc)" "$@"
fi
