#include "services/rfdi/calibrate.h"

#include <atomic>
#include <cstdio>
#include <exception>
#include <functional>
#include <iostream>
#include <mutex>
#include <thread>

#include "common/config/config.h"
#include "common/record/recording.h"
#include "common/record/replay_reader.h"
#include "common/report/output.h"
#include "common/sim/calibrate.h"
#include "common/sim/replay.h"
#include "common/sim/simulation.h"
#include "services/rfdi/replay.h"

namespace rfdi {
namespace {

const char* const kWho = "rfdi calibrate";

// Bad input found while running (a recording that is not fault-free): exit 2.
class Refused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Runs every task on `jobs` threads (a run's result does not depend on the thread that ran it),
// each result at its task's position. Rethrows the first exception a task threw.
std::vector<ResidualPeaks> run_all(const std::vector<std::function<ResidualPeaks()>>& tasks,
                                   int jobs) {
  std::vector<ResidualPeaks> results(tasks.size());
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  std::exception_ptr error;
  auto work = [&] {
    while (!failed) {
      const size_t i = next++;
      if (i >= tasks.size()) break;
      try {
        results[i] = tasks[i]();
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> pool;
  const int n = std::max(1, std::min<int>(jobs, static_cast<int>(tasks.size())));
  for (int j = 0; j < n; ++j) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  return results;
}

std::string fault_text(const FaultSpec& f) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "joint %d %s at %.3f s", f.joint + 1,
                std::string(fault_type_name(f.type)).c_str(), f.onset_s);
  return buf;
}

// The configured faults as an error, naming where they were set.
void refuse_faults(const ConfigBuilder& b, const std::string& what) {
  const config::Config c = b.config();
  if (c.faults_size() == 0) return;
  std::string where = b.origin("faults[0]");
  throw ConfigError(what + " has " + std::to_string(c.faults_size()) + " fault" +
                    (c.faults_size() > 1 ? "s" : "") + " (the first set by " +
                    (where.empty() ? "a layer" : where) +
                    "): calibration needs fault-free runs");
}

// The layered configuration of the in-process runs.
ConfigBuilder layered(const CalibrateFlags& f) {
  ConfigBuilder b;
  for (const auto& c : f.configs) b.add_file(c);
  for (const auto& s : f.sets) b.set(s);
  return b;
}

// One in-process run's parameters: seed `seed`, advisory.
SystemParams seed_params(const CalibrateFlags& f, uint64_t seed) {
  ConfigBuilder b = layered(f);
  b.set("run.seed=" + std::to_string(seed), kWho);
  b.set("supervisor.apply_responses=false", kWho);
  return b.build();
}

ResidualPeaks run_seed(const SystemParams& p) {
  PeakMeter m("seed " + std::to_string(p.seed), static_cast<int>(p.plant.q0.size()));
  Simulation sim(p);
  sim.run([&](const StepView& v) { m.add(v.sample, v.detection, sim.estimators().detector()); });
  return m.peaks();
}

// One recording's measurements through the detector of its configuration. Throws Refused if a
// fault was in it.
ResidualPeaks run_recording(const std::string& path, const record::RecordingInfo& in,
                            const SystemParams& p) {
  PeakMeter m(path, static_cast<int>(p.plant.q0.size()));
  Replay replay(p);
  const record::StepsRead read = record::read_steps(
      path, p, in.scan.complete,
      [&](const FaultSpec& x) {
        throw Refused(path + ": a fault was injected while it ran (" + fault_text(x) +
                      "): calibration needs fault-free recordings");
      },
      [&](const RecordedStep& r) {
        const ReplayStepView v = replay.step(r);
        m.add(r.sample, v.detection, v.detector);
      });
  if (read.fault_steps > 0) {
    throw Refused(path + ": its truth has a fault active at " + std::to_string(read.fault_steps) +
                  " steps: calibration needs fault-free recordings");
  }
  if (read.steps == 0) throw Refused(path + ": no step in it to calibrate from");
  return m.peaks();
}

std::string list(const std::vector<std::string>& v, const std::string& flag) {
  std::string s;
  for (const auto& x : v) s += ", " + flag + " " + x;
  return s;
}

std::string vec_text(const Vec& v) {
  std::string s = "[";
  for (int i = 0; i < v.size(); ++i) s += (i ? ", " : "") + exact_number(v[i]);
  return s + "]";
}

}  // namespace

CLI::App* add_calibrate_command(CLI::App& app, CalibrateFlags& f) {
  auto* c = app.add_subcommand(
      "calibrate", "Set the detector thresholds from the peak residual of fault-free runs (or "
                   "recordings) times a margin, and write them as a configuration fragment");
  c->add_option("recordings", f.recordings,
                "Fault-free recordings (--record) to calibrate from instead of in-process runs");
  c->add_option("--config", f.configs, "Configuration of the runs (repeatable; over a "
                "recording's own)")->check(CLI::ExistingFile);
  c->add_option("--set", f.sets, "Override one field: PATH=VALUE (repeatable)");
  c->add_option("--seeds", f.seeds, "In-process runs: seeds run.seed .. run.seed + N - 1")
      ->check(CLI::Range(1, 100000));
  c->add_option("--margin", f.margin, "Thresholds = margin x the largest peak (> 1)");
  c->add_option("--jobs", f.jobs, "Threads (default: one per hardware thread)")
      ->check(CLI::Range(1, 1024));
  c->add_option("--out", f.out, "Write the fragment here (default: stdout)");
  return c;
}

int run_calibrate(const CalibrateFlags& f) {
  if (!(f.margin > 1.0) || !std::isfinite(f.margin)) {
    std::cerr << kWho << ": --margin: expected a finite factor > 1, got " << f.margin
              << " (at 1 or below the calibration runs themselves would raise detections)\n";
    return 2;
  }
  if (const std::string why = check_output_paths(f.out, ""); !why.empty()) {
    std::cerr << kWho << ": " << why << "\n";
    return 2;
  }
  const int jobs =
      f.jobs > 0 ? f.jobs : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::function<ResidualPeaks()>> tasks;
  std::vector<std::string> about;
  // The configuration the thresholds are for (the fragment is loaded back over it).
  ConfigBuilder target;
  SystemParams p;
  std::vector<SystemParams> params;
  std::vector<record::RecordingInfo> infos;
  std::vector<ReplayConfig> configs;
  try {
    if (f.recordings.empty()) {
      target = layered(f);
      refuse_faults(target, "the configuration");
      p = target.build();
      for (int i = 0; i < f.seeds; ++i) params.push_back(seed_params(f, p.seed + static_cast<uint64_t>(i)));
      for (const auto& sp : params) tasks.emplace_back([&sp] { return run_seed(sp); });
      about.push_back(std::to_string(f.seeds) + " in-process fault-free runs of " +
                      exact_number(p.duration_s) + " s, seeds " + std::to_string(p.seed) + ".." +
                      std::to_string(p.seed + static_cast<uint64_t>(f.seeds) - 1) +
                      ", advisory (supervisor.apply_responses=false)");
      about.push_back("configuration: the defaults" + list(f.configs, "--config") +
                      list(f.sets, "--set"));
    } else {
      for (const auto& path : f.recordings) {
        record::RecordingInfo in = record::read_info(path);
        if (!in.rfdi) throw Refused(path + ": not an rfdi recording");
        ReplayConfig rc = replay_config(in, f.configs, f.sets, kWho);
        if (!rc.p.plant.faults.empty()) {
          throw Refused(path + ": a recording with a fault in it (" +
                        fault_text(rc.p.plant.faults.front()) +
                        ", its configuration): calibration needs fault-free recordings");
        }
        infos.push_back(std::move(in));
        configs.push_back(std::move(rc));
      }
      for (size_t i = 1; i < configs.size(); ++i) {
        if (configs[i].p.detector.alpha != configs[0].p.detector.alpha ||
            configs[i].p.detector.beta != configs[0].p.detector.beta ||
            configs[i].p.plant.q0.size() != configs[0].p.plant.q0.size()) {
          throw Refused(f.recordings[i] + ": another detector filter (alpha, beta) or joint "
                        "count than " + f.recordings[0] + ": one threshold cannot hold for both");
        }
      }
      p = configs.front().p;
      target.add_text(infos.front().config_text, f.recordings.front() + ":config.pbtxt");
      for (const auto& c : f.configs) target.add_file(c);
      for (const auto& s : f.sets) target.set(s);
      for (size_t i = 0; i < configs.size(); ++i) {
        tasks.emplace_back([&, i] { return run_recording(f.recordings[i], infos[i], configs[i].p); });
      }
      about.push_back(std::to_string(f.recordings.size()) + " fault-free recording" +
                      (f.recordings.size() > 1 ? "s" : "") + ", each through the detector of its " +
                      "own configuration" + list(f.configs, "--config") + list(f.sets, "--set"));
    }
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    std::cerr << (what.rfind(kWho, 0) == 0 ? "" : std::string(kWho) + ": ") << what
              << (what.empty() || what.back() != '\n' ? "\n" : "");
    return 2;
  } catch (const Refused& e) {
    std::cerr << kWho << ": " << e.what() << "\n";
    return 2;
  } catch (const mcap::McapError& e) {
    std::cerr << kWho << ": " << e.what() << "\n";
    return 2;
  }
  std::vector<ResidualPeaks> runs;
  try {
    runs = run_all(tasks, jobs);
  } catch (const Refused& e) {
    std::cerr << kWho << ": " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << kWho << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << kWho << ": " << e.what() << "\n";
    return 1;
  }
  for (const auto& r : runs) {
    if (r.suspended_steps > 0) {
      about.push_back(r.label + ": " + std::to_string(r.suspended_steps) +
                      " steps with a joint braked (or just released) left out");
    }
  }
  try {
    const Calibration c = calibrate(runs, f.margin);
    std::string before = "the thresholds it replaces: mu = " + vec_text(p.detector.mu) + "; the peaks are";
    for (int i = 0; i < c.n; ++i) {
      char buf[48];
      std::snprintf(buf, sizeof buf, " %.3f mu%d", c.peak[i] / p.detector.mu[i], i + 1);
      before += buf;
    }
    about.push_back("detector: alpha " + exact_number(p.detector.alpha) + ", beta " +
                    exact_number(p.detector.beta) +
                    " (the thresholds hold for this filter: calibrate again if it changes); " +
                    before + " of them");
    about.push_back("load it last (a scenario may set detector.mu itself): rfdi sim --config "
                    "SCENARIO --config THIS");
    std::vector<std::string> head = {std::string("Written by rfdi calibrate (rfdi ") +
                                         record::rfdi_version() + ", " + record::rfdi_commit() +
                                         "): detector.mu = margin x the largest fault-free",
                                     "residual |eps| per joint, over the steps the detector "
                                     "watches, start-up included (README \"Calibration\")."};
    head.insert(head.end(), about.begin(), about.end());
    const std::string text = fragment_text(c, runs, head);
    // The fragment loads, over the configuration it was made for.
    target.add_text(text, "the calibrated fragment");
    const SystemParams check = target.build();
    for (int i = 0; i < c.n; ++i) {
      if (check.detector.mu[i] != c.mu[i]) throw std::logic_error("the fragment does not read back");
    }
    if (f.out.empty()) {
      std::cout << text;
    } else {
      // The figures on stdout, the fragment in its file.
      for (size_t at = 0; at < text.size();) {
        const size_t end = text.find('\n', at);
        const std::string line = text.substr(at, end - at);
        if (line.rfind("#", 0) == 0) std::cout << (line.size() > 2 ? line.substr(2) : "") << "\n";
        at = end == std::string::npos ? text.size() : end + 1;
      }
      write_file_atomically(f.out, text);
      std::cout << "wrote " << f.out << ": detector { mu: " << vec_text(check.detector.mu)
                << " }\n";
    }
    return 0;
  } catch (const ConfigError& e) {
    std::cerr << kWho << ": the thresholds found do not make a valid configuration: " << e.what()
              << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << kWho << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << kWho << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace rfdi
