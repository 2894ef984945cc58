// `rfdi calibrate [--config FILE]... [--set PATH=VALUE]... [--seeds N] [--margin M] [--jobs N]
// [--out FRAGMENT.pbtxt] [RECORDING.mcap...]`: the detector thresholds from fault-free runs
// (common/sim/calibrate.h), written as a configuration fragment that --config layers on top of
// anything (it sets detector.mu alone).
//
// Without recordings: N in-process fault-free runs (seeds run.seed .. run.seed + N - 1 of the
// layered configuration, advisory: supervisor.apply_responses is set false, so that the arm moves
// the same whatever the thresholds being replaced detect), on every core. With recordings: each
// one's measurements through the detector of its own configuration (with --config and --set
// layered over it, as `rfdi replay` does); a recording with a fault in it (configured, injected,
// or active in its truth) is refused, named. Either way a configuration with faults is refused.
//
// The figures (per run, the peak |eps| per joint and when; the largest, the margin and the
// thresholds) go to stdout; the fragment, which repeats them as comments, to --out (default:
// stdout, after them). The fragment is loaded back before it is written.
// Exit status: 0 written; 1 a run-time failure; 2 bad input (flags, configuration, a recording
// that is not fault-free or not a recording, an output that cannot be written).
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace rfdi {

struct CalibrateFlags {
  std::vector<std::string> configs, sets, recordings;
  int seeds = 8;
  double margin = 1.5;
  int jobs = 0;  // 0: one per hardware thread
  std::string out;
};

// Adds the `calibrate` subcommand.
CLI::App* add_calibrate_command(CLI::App& app, CalibrateFlags& f);
int run_calibrate(const CalibrateFlags& f);

}  // namespace rfdi
