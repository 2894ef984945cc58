// Reads a recording (recording.h) for `rfdi replay` and `rfdi calibrate`: what it says about its
// run (configuration, report, metadata) and its steps as common/sim/replay.h takes them.
//
// Steps are assembled by k from rfdi/plant/state, truth and rfdi/control/torque (what a replay
// needs) and the recorded residual and signature (to compare with). A run's recording holds the
// samples in the order the recorder received them, so the streams of a step come apart; but each
// stream's samples come in order (one reliable writer each), so once a step has all five, every
// step before it has all it will ever have: those are handed over in order, one lacking a torque
// or a truth with the last one standing in (counted, as the recorder counts steps it filled in),
// one without a state skipped (a gap: the estimators restart their filters, as the services do).
// A stream that stopped (a service died) holds at most 8192 steps back. At the end of a cut
// recording the steps up to the last with a state, truth and torque are handed over, the rest
// are incomplete because the file ends there: not replayed (counted). Samples that do not decode,
// or that the run's bounds reject, are counted and left out; so is a second sample of a stream
// for a step (a replayed history, a stranger on the bus: a run's recording holds the bus as it
// was), and one for a step already handed over (late).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "common/config/system_params.h"
#include "common/record/mcap_reader.h"
#include "common/sim/replay.h"

namespace rfdi::record {

// What a recording says about its run, beside the messages (a first pass over the file).
struct RecordingInfo {
  std::string path;
  mcap::Scan scan;                          // of the whole file, no messages kept
  bool has_config = false, has_report = false;
  std::string config_text, report_json;     // the attachments config.pbtxt and report.json
  std::map<std::string, std::string> meta;  // the metadata record "rfdi"
  bool rfdi = false;                        // every rfdi channel is there
  [[nodiscard]] std::string value(const std::string& key) const {
    const auto it = meta.find(key);
    return it == meta.end() ? std::string() : it->second;
  }
};

// Throws mcap::McapError (naming the path) if the file cannot be read or is not MCAP.
[[nodiscard]] RecordingInfo read_info(const std::string& path);

// What reading the steps found besides them.
struct StepsRead {
  int64_t steps = 0;      // handed over
  int64_t filled_in = 0;  // of those, with a torque or truth of the step before standing in
  int64_t lost = 0;       // steps without a state before the last one handed over
  int64_t cut_off = 0;    // steps after the last whole one of a cut recording: not handed over
  int64_t rejected = 0;   // samples that did not decode or that the run's bounds reject
  int64_t duplicates = 0;  // a second sample of a stream for one step
  int64_t late = 0;        // a sample for a step already handed over
  std::vector<IssuedCommand> commands;  // rfdi/supervisor/accommodation, by number
  std::vector<uint64_t> acks;           // rfdi/operator/ack: the alert ids, in order
  std::vector<FaultSpec> injected;      // rfdi/plant/injected, applied ones
  int64_t fault_steps = 0;              // steps whose truth has a fault active on some joint
};

// Reads the steps of the recording at `path` for a run of `p` (its joints, steps and start), in
// order of k: on_fault sees every applied injection when it comes (before the steps after it),
// on_step every step. `whole`: the file is complete (read_info), so steps at its end missing a
// stream are handed over with stand-ins rather than cut off. Throws mcap::McapError.
StepsRead read_steps(const std::string& path, const SystemParams& p, bool whole,
                     const std::function<void(const FaultSpec&)>& on_fault,
                     const std::function<void(const RecordedStep&)>& on_step);

}  // namespace rfdi::record
