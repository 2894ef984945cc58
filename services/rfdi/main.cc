// rfdi: the command-line tool. `rfdi sim` runs a whole scenario in one process.
//
// Exit status: 0 success, 1 a run-time failure (e.g. an output that cannot be written),
// 2 bad input (flags, configuration, fault specifications) — reported before anything runs.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "common/config/config.h"
#include "common/report/report.h"
#include "common/sim/simulation.h"
#include "services/rfdi/summary.h"
#include "services/rfdi/trace.h"

namespace {

struct SimFlags {
  std::vector<std::string> configs, sets, faults, mismatches;
  std::string report, trace;
  double noise_scale = -1, duration = -1;
  int64_t seed = -1;
};

rfdi::SystemParams load(const SimFlags& f) {
  rfdi::ConfigBuilder b;
  for (const auto& c : f.configs) b.add_file(c);
  for (const auto& s : f.sets) b.set(s);
  for (const auto& m : f.mismatches) b.add_mismatch(m);
  if (f.noise_scale >= 0) b.set("plant.sensors.noise_scale=" + std::to_string(f.noise_scale), "--noise-scale");
  if (f.duration >= 0) b.set("run.duration_s=" + std::to_string(f.duration), "--duration");
  if (f.seed >= 0) b.set("run.seed=" + std::to_string(f.seed), "--seed");
  for (const auto& x : f.faults) b.add_fault(x);
  return b.build();
}

int run_sim(const SimFlags& f) {
  rfdi::SystemParams p;
  try {
    p = load(f);
  } catch (const rfdi::ConfigError& e) {
    std::cerr << "rfdi sim: " << e.what() << (std::string(e.what()).back() == '\n' ? "" : "\n");
    return 2;
  }
  std::unique_ptr<rfdi::TraceWriter> trace;
  try {
    if (!f.trace.empty()) trace = std::make_unique<rfdi::TraceWriter>(f.trace, p.plant.q0.size());
    rfdi::Simulation sim(p);
    const bool bar = isatty(STDERR_FILENO) != 0;
    const int64_t tick = std::max<int64_t>(1, p.steps / 50);
    const auto t0 = std::chrono::steady_clock::now();
    sim.run([&](const rfdi::StepView& v) {
      if (trace) trace->write(v);
      if (bar && v.sample.k % tick == 0) {
        const int done = static_cast<int>(50 * v.sample.k / p.steps);
        std::fprintf(stderr, "\r[%-50s] %5.1f s", std::string(done, '#').c_str(), v.sample.t);
      }
    });
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (bar) std::fprintf(stderr, "\r%*s\r", 70, "");
    if (trace) trace->finish();
    const rfdi::Json report =
        rfdi::make_report(p, "sim", sim.steps_done(), sim.evaluator(), sim.supervisor(),
                          sim.identifier().method(), {wall, sim.steps_done() * p.dt});
    const std::string text = report.dump(2) + "\n";
    if (!f.report.empty()) {
      rfdi::write_file_atomically(f.report, text);
    } else {
      std::cout << text;
    }
    return 0;
  } catch (const std::invalid_argument& e) {
    std::cerr << "rfdi sim: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "rfdi sim: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rfdi: fault detection, identification and accommodation for robot manipulators"};
  app.require_subcommand(1);
  SimFlags f;
  auto* sim = app.add_subcommand("sim", "Run a scenario in one process and write its report");
  sim->add_option("--config", f.configs, "Configuration file (text protobuf); repeatable, later wins")
      ->check(CLI::ExistingFile);
  sim->add_option("--set", f.sets, "Override one field: PATH=VALUE (repeatable)");
  sim->add_option("--fault", f.faults,
                  "Inject a fault: joint=N,type=free_swinging|locked|ramp|saturated[,onset=S]"
                  "[,slope=X][,tau_max=X] (repeatable; replaces the configured faults)");
  sim->add_option("--model-mismatch", f.mismatches,
                  "Scale a true plant parameter: NAME=FACTOR, NAME in p1 p2 p3 fd1 fd2 fs1 fs2");
  sim->add_option("--noise-scale", f.noise_scale, "Scale sensor noise and quantization")
      ->check(CLI::NonNegativeNumber);
  sim->add_option("--seed", f.seed, "Random seed")->check(CLI::NonNegativeNumber);
  sim->add_option("--duration", f.duration, "Run length, s")->check(CLI::PositiveNumber);
  sim->add_option("--report", f.report, "Write the JSON report here (default: stdout)");
  sim->add_option("--trace", f.trace, "Write every step as CSV here");
  std::vector<std::string> summary_reports;
  auto* summary = app.add_subcommand("summary", "Print a table of detection and identification results");
  summary->add_option("reports", summary_reports, "Report files (JSON)")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  if (sim->parsed()) return run_sim(f);
  if (summary->parsed()) return rfdi::print_summary(summary_reports);
  return 2;
}
