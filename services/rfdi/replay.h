// `rfdi replay FILE.mcap [--config FILE]... [--set PATH=VALUE]... [--report OUT.json]
// [--trace OUT.csv]`: the detector, identifier and supervisor run offline over a recording's
// measurements (common/sim/replay.h), with the recording's own configuration (its attachment
// config.pbtxt) and whatever --config and --set change of the estimators', and the report written
// as `rfdi sim` writes it, with a "replay" section at its end saying what was replayed and how.
//
// Only the estimators' settings can change: detector, identifier, supervisor (classifier and
// responses included); dds, realtime and run.mode do nothing offline. The rest (run, robot, plant with its
// sensors and noise, faults, fault_defaults, controller) made the measurements: changing any of it
// is bad input, naming each field and where it was set.
// With the recording's own settings the report equals the recorded report.json but for "timing"
// (and the "replay" section); the command checks that and says so.
//
// Exit status: 0 replayed (also a cut recording, up to its last whole chunk: said on stderr and
// in the report); 1 a run-time failure, or a sim or lockstep recording replayed with its own
// settings that does not give its report; 2 bad input (not an rfdi recording, no configuration in
// it, a setting that cannot change, an output that cannot be written), before anything runs.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "common/config/rfdi_config.pb.h"
#include "common/config/system_params.h"
#include "common/record/replay_reader.h"
#include "common/report/report.h"

namespace rfdi {

struct ReplayFlags {
  std::string file;
  std::vector<std::string> configs, sets;
  std::string report, trace;
};

// Adds the `replay` subcommand.
CLI::App* add_replay_command(CLI::App& app, ReplayFlags& f);
int replay_recording(const ReplayFlags& f);

// The fields (dotted paths as --set names them; a repeated field as a whole) whose values differ
// between two configurations.
[[nodiscard]] std::vector<std::string> differing_fields(const config::Config& a,
                                                        const config::Config& b);
// Whether a replay may change the field at `path`: the estimators' settings (detector,
// identifier, supervisor) and what does nothing offline (dds, realtime, run.mode).
[[nodiscard]] bool replay_may_change(const std::string& path);

// A recording's configuration for a replay: its config.pbtxt, then each of `configs`, then each
// of `sets`. Throws ConfigError: no configuration in the recording, a bad file or value, or a
// field that cannot change in replay (each named, with where it was set).
struct ReplayConfig {
  SystemParams p;
  config::Config recorded, merged;
  std::vector<std::string> changed;  // differing_fields(recorded, merged)
};
[[nodiscard]] ReplayConfig replay_config(const record::RecordingInfo& in,
                                         const std::vector<std::string>& configs,
                                         const std::vector<std::string>& sets,
                                         const std::string& who);

// The report of the recording `file` replayed with its own settings, as `rfdi replay FILE` writes
// it but without the "replay" section; of a recording cut off, the report of the steps up to its
// last whole chunk (what `rfdi figures` draws a cut recording's events from). Throws
// mcap::McapError (not a readable recording) and ConfigError (not rfdi's, or no configuration).
[[nodiscard]] Json replayed_report(const std::string& file);

}  // namespace rfdi
