// `rfdi sim --record FILE` (the in-process simulation recorded as the services publish it,
// common/record/sim_recording.h) and `rfdi mcap-info FILE`: what a recording holds and, for one
// cut off (a killed run), where it stops.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "common/record/sim_recording.h"

namespace rfdi {

// A recording of `rfdi sim`. Throws mcap::McapError (naming the path) if it cannot be written.
class SimRecording {
 public:
  SimRecording(const std::string& path, const SystemParams& p, const config::Config& merged);
  // Every step, from Simulation::run's on_step.
  void step(const StepView& v, const Simulation& sim) { rec_.step(v, sim); }
  // The report as the last attachment, then the summary and footer.
  void finish(const std::string& report_json) { w_.finish(report_json, rec_.last_ns()); }

 private:
  record::Writer w_;
  record::SimRecorder rec_;
};

struct McapInfoFlags {
  std::string path;
  bool json = false;
};

// Adds the `mcap-info` subcommand.
CLI::App* add_mcap_info_command(CLI::App& app, McapInfoFlags& f);
// Prints the recording's channels (topic, type, message count), time span, chunks, attachments
// and metadata, and whether it is whole; for a file cut off, "truncated after chunk N at
// t = T s" and why reading stopped there. --json: the same as one JSON object.
// Exit status: 0 a whole recording, every CRC and index consistent; 1 one cut off or damaged (what
// could be read is printed); 2 not a readable MCAP file.
int mcap_info(const McapInfoFlags& f);

}  // namespace rfdi
