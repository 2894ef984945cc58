// rfdi: the command-line tool. `rfdi sim` runs a whole scenario in one process; `rfdi run` runs it
// on the distributed system; `rfdi alerts` and `rfdi ack` are the operator's console.
//
// Exit status: 0 success, 1 a run-time failure (e.g. an output whose writing failed),
// 2 bad input (flags, configuration, fault specifications, outputs that cannot be written) —
// reported before anything runs.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "common/config/config.h"
#include "common/report/output.h"
#include "common/report/report.h"
#include "common/sim/simulation.h"
#include "services/rfdi/summary.h"
#include "common/report/trace.h"
#include "services/common/service.h"
#include "services/rfdi/console.h"
#include "services/rfdi/webconsole.h"
#include "services/rfdi/figures.h"
#include "services/rfdi/recording.h"
#include "services/rfdi/inspect.h"
#include "services/rfdi/replay.h"
#include "services/rfdi/calibrate.h"
#include "services/rfdi/run.h"
#include "services/rfdi/sweep.h"

namespace {

struct SimFlags {
  rfdi::ConfigFlags config;
  std::string report, trace, record;
};

int run_sim(const SimFlags& f) {
  rfdi::SystemParams p;
  rfdi::config::Config merged;
  try {
    p = rfdi::load_config(f.config, &merged);
  } catch (const rfdi::ConfigError& e) {
    std::cerr << "rfdi sim: " << e.what() << (std::string(e.what()).back() == '\n' ? "" : "\n");
    return 2;
  }
  // Outputs that cannot be written (or would replace each other) are bad input: nothing runs.
  if (const std::string why = rfdi::check_output_paths(f.report, f.trace, f.record); !why.empty()) {
    std::cerr << "rfdi sim: " << why << "\n";
    return 2;
  }
  std::unique_ptr<rfdi::TraceWriter> trace;
  std::unique_ptr<rfdi::SimRecording> recording;
  try {
    if (!f.trace.empty()) trace = std::make_unique<rfdi::TraceWriter>(f.trace, p.plant.q0.size());
    if (!f.record.empty()) recording = std::make_unique<rfdi::SimRecording>(f.record, p, merged);
    rfdi::Simulation sim(p);
    const bool bar = isatty(STDERR_FILENO) != 0;
    const int64_t tick = std::max<int64_t>(1, p.steps / 50);
    const auto t0 = std::chrono::steady_clock::now();
    sim.run([&](const rfdi::StepView& v) {
      if (recording) recording->step(v, sim);
      if (trace) {
        std::array<rfdi::FaultClass, rfdi::kMaxJoints> classes{};
        for (int i = 0; i < v.sample.q.size(); ++i) classes[i] = v.supervisor.current_class(i);
        trace->write({v.sample, v.truth, v.command, v.detection, v.signature, classes.data()});
      }
      if (bar && v.sample.k % tick == 0) {
        const int done = static_cast<int>(50 * v.sample.k / p.steps);
        std::fprintf(stderr, "\r[%-50s] %5.1f s", std::string(done, '#').c_str(), v.sample.t);
      }
    });
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (bar) std::fprintf(stderr, "\r%*s\r", 70, "");
    if (trace) trace->finish();
    const rfdi::Json report =
        rfdi::make_report(p, "sim", sim.steps_done(), sim.evaluator(), sim.supervisor().record(),
                          sim.identifier().method(), {wall, sim.steps_done() * p.dt, {}});
    const std::string text = report.dump(2) + "\n";
    if (recording) recording->finish(text);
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
  rfdi::add_config_flags(*sim, f.config, false);
  sim->add_option("--report", f.report, "Write the JSON report here (default: stdout)");
  sim->add_option("--trace", f.trace, "Write every step as CSV here");
  sim->add_option("--record", f.record,
                  "Record every step's topics as MCAP here (as rfdi run --record does)");

  rfdi::RunFlags rf;
  auto* run = app.add_subcommand(
      "run", "Run a scenario on the distributed system: the six services over Fast DDS");
  rfdi::add_config_flags(*run, rf.config, true);
  run->add_option("--report", rf.report, "Have the recorder write the JSON report here");
  run->add_option("--trace", rf.trace, "Have the recorder write every step as CSV here");
  run->add_option("--record", rf.record,
                  "Have the recorder record every topic as MCAP here (written as the run goes)");
  run->add_option("--run-dir", rf.run_dir,
                  "Directory for the run's configuration, logs and service list (default: a new "
                  "/tmp/rfdi-run-* directory)");
  run->add_option("--linger", rf.linger_s,
                  "Realtime: seconds the survivors keep running after a service dies")
      ->check(CLI::NonNegativeNumber);

  rfdi::ConsoleFlags cf;
  auto* alerts = app.add_subcommand("alerts", "Show the supervisor's alerts (also those raised before)");
  auto* ack = app.add_subcommand("ack", "Acknowledge an alert and wait for the supervisor to confirm");
  auto* inject = app.add_subcommand(
      "inject", "Have the running plant apply a fault now (or at its onset) and print its answer");
  for (auto* c : {alerts, ack, inject}) {
    c->add_option("--domain", cf.domain, "DDS domain id")->check(CLI::Range(0, 232));
    c->add_option("--profile", cf.profile, "Fast DDS XML profile file (default: the built-in deploy/dds/local.xml)")
        ->check(CLI::ExistingFile);
    c->add_option("--wait", cf.wait_s, "Seconds to wait for discovery")->check(CLI::PositiveNumber);
    c->add_option("--secure", cf.security_dir,
                  "DDS Security credentials directory (deploy/security/make-credentials.sh makes one)");
    c->add_option("--identity", cf.identity, "Whose credentials in the --secure directory (default: operator)");
  }
  alerts->add_flag("--follow,-f", cf.follow, "Keep printing alerts and updates until Ctrl-C");
  ack->add_option("id", cf.id, "Alert id")->required()->check(CLI::PositiveNumber);
  ack->add_option("--who", cf.who, "Who acknowledges (default: the user name)");
  inject->add_option("--fault", cf.fault,
                     "joint=N,type=free_swinging|locked|ramp|saturated[,onset=S][,slope=X][,tau_max=X] "
                     "(no onset: from the next step)")
      ->required();
  inject->add_option("--config", cf.configs,
                     "Configuration whose fault_defaults fill slope and tau_max (repeatable)")
      ->check(CLI::ExistingFile);
  inject->add_option("--who", cf.who, "Who injects (default: the user name)");

  rfdi::InspectFlags inf;
  const rfdi::InspectCommands inspect = rfdi::add_inspect_commands(app, inf);

  rfdi::McapInfoFlags mf;
  auto* mcap_info = rfdi::add_mcap_info_command(app, mf);
  rfdi::FiguresFlags ff;
  auto* figures = rfdi::add_figures_command(app, ff);

  std::vector<std::string> summary_reports;
  auto* summary = app.add_subcommand("summary", "Print a table of detection and identification results");
  summary->add_option("reports", summary_reports, "Report files (JSON)")->required();
  rfdi::SweepFlags wf;
  auto* sweep = rfdi::add_sweep_command(app, wf);
  rfdi::ReplayFlags rpf;
  auto* replay = rfdi::add_replay_command(app, rpf);
  rfdi::CalibrateFlags cbf;
  auto* calibrate = rfdi::add_calibrate_command(app, cbf);
  rfdi::WebConsoleFlags wcf;
  auto* web_console = rfdi::add_web_console_command(app, wcf);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  if (sim->parsed()) return run_sim(f);
  if (run->parsed()) return rfdi::run_system(rf);
  if (alerts->parsed()) return rfdi::show_alerts(cf);
  if (ack->parsed()) return rfdi::acknowledge_alert(cf);
  if (inject->parsed()) return rfdi::inject_fault(cf);
  if (inspect.topics->parsed()) return rfdi::list_topics(inf);
  if (inspect.echo->parsed()) return rfdi::echo_topic(inf);
  if (inspect.top->parsed()) return rfdi::show_top(inf);
  if (summary->parsed()) return rfdi::print_summary(summary_reports);
  if (mcap_info->parsed()) return rfdi::mcap_info(mf);
  if (figures->parsed()) return rfdi::draw_figures(ff);
  if (sweep->parsed()) return rfdi::run_sweep(wf, argc, argv);
  if (replay->parsed()) return rfdi::replay_recording(rpf);
  if (calibrate->parsed()) return rfdi::run_calibrate(cbf);
  if (web_console->parsed()) return rfdi::serve_web_console(wcf);
  return 2;
}
