// `rfdi sweep`: the Monte-Carlo sweep of common/sim/sweep.h run on every core (a pool of
// std::threads; a case's result does not depend on which thread ran it), progress on stderr (a bar
// on a terminal, else a line every 10 %), and into --out DIR: cases.csv (one row per case),
// summary.json and summary.md, each written whole or not at all.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

namespace rfdi {

struct SweepFlags {
  std::string cases = "standard";  // or "small"
  std::string out, label;
  std::vector<std::string> configs, sets;
  int jobs = 0;  // 0: one per hardware thread
  uint64_t seed = 1;
};

// Adds the `sweep` subcommand and its flags to `app`.
CLI::App* add_sweep_command(CLI::App& app, SweepFlags& f);
// Exit status: 0 done (whether or not the targets are met), 1 a run-time failure (a case failed,
// an output cannot be written), 2 bad input (configuration), reported before any case runs.
// argc/argv: the command line, for the summaries' header.
int run_sweep(const SweepFlags& f, int argc, char** argv);

}  // namespace rfdi
