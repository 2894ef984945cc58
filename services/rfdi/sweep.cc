#include "services/rfdi/sweep.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <thread>

#include "common/config/config.h"
#include "common/report/report.h"
#include "common/sim/sweep.h"

#ifndef RFDI_SOURCE_DIR
#define RFDI_SOURCE_DIR "."
#endif

namespace rfdi {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The fault-free scenario of the source tree this binary was built from, else of the working
// directory; "" if neither is there.
std::string base_scenario() {
  for (const std::string& dir : {std::string(RFDI_SOURCE_DIR), std::string(".")}) {
    const std::string path = dir + "/deploy/scenarios/fault_free.pbtxt";
    if (access(path.c_str(), R_OK) == 0) return path;
  }
  return "";
}

std::string command_line(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a.empty() || a.find_first_of(" \t\"'$\\|&;<>()*?`") != std::string::npos) {
      std::string q = "'";
      for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
      a = q + "'";
    }
    s += (i ? " " : "") + a;
  }
  return s;
}

class Progress {
 public:
  Progress(size_t total, Clock::time_point t0)
      : total_(total), t0_(t0), bar_(isatty(STDERR_FILENO) != 0) {}
  void show(size_t done) {
    const double t = since(t0_);
    if (bar_) {
      const int w = static_cast<int>(40 * done / total_);
      const double eta = done > 0 ? t * (total_ - done) / done : 0.0;
      std::fprintf(stderr, "\r[%-40s] %zu/%zu cases %6.1f s, %5.0f s to go",
                   std::string(w, '#').c_str(), done, total_, t, eta);
    } else {
      const size_t tenth = 10 * done / total_;
      if (tenth > last_tenth_) {
        last_tenth_ = tenth;
        std::fprintf(stderr, "rfdi sweep: %3zu %% (%zu of %zu cases), %.1f s\n", 10 * tenth, done,
                     total_, t);
      }
    }
  }
  void finish() {
    if (bar_) std::fprintf(stderr, "\r%*s\r", 80, "");
  }

 private:
  size_t total_;
  Clock::time_point t0_;
  bool bar_;
  size_t last_tenth_ = 0;
};

// Runs every case on `jobs` threads, each result stored at its case's position. Rethrows the
// first exception a case threw (the others stop taking cases).
std::vector<CaseResult> run_all(const SweepBase& base, const std::vector<SweepCase>& cases,
                                int jobs, Progress& progress) {
  std::vector<CaseResult> results(cases.size());
  std::atomic<size_t> next{0}, done{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  std::condition_variable cv;
  std::exception_ptr error;
  auto work = [&] {
    while (!failed) {
      const size_t i = next++;
      if (i >= cases.size()) break;
      try {
        results[i] = run_case(base, cases[i]);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        failed = true;
      }
      ++done;
      cv.notify_one();
    }
  };
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j) pool.emplace_back(work);
  {
    std::unique_lock<std::mutex> lock(mu);
    while (done < cases.size() && !failed) {
      cv.wait_for(lock, std::chrono::milliseconds(200));
      progress.show(done);
    }
  }
  for (auto& t : pool) t.join();
  progress.finish();
  if (error) std::rethrow_exception(error);
  return results;
}

}  // namespace

CLI::App* add_sweep_command(CLI::App& app, SweepFlags& f) {
  auto* c = app.add_subcommand(
      "sweep", "Run many simulated cases over the fault space and summarize them against targets");
  c->add_option("--cases", f.cases, "standard (about 1200 runs) or small (82 runs, for tests)")
      ->check(CLI::IsMember({"standard", "small"}));
  c->add_option("--out", f.out, "Directory for cases.csv, summary.json and summary.md")->required();
  c->add_option("--jobs", f.jobs, "Threads (default: one per hardware thread)")
      ->check(CLI::Range(1, 1024));
  c->add_option("--seed", f.seed, "Sweep seed: every case's parameters follow from it");
  c->add_option("--config", f.configs, "Configuration layered over every case (repeatable)")
      ->check(CLI::ExistingFile);
  c->add_option("--set", f.sets, "Override one field in every case: PATH=VALUE (repeatable)");
  c->add_option("--label", f.label, "Shown in the summaries' header, e.g. the git commit");
  return c;
}

int run_sweep(const SweepFlags& f, int argc, char** argv) {
  const auto t0 = Clock::now();
  SweepBase base;
  base.scenario = base_scenario();
  if (base.scenario.empty()) {
    std::cerr << "rfdi sweep: cannot find deploy/scenarios/fault_free.pbtxt (in the source tree "
                 "or the working directory)\n";
    return 2;
  }
  base.configs = f.configs;
  base.sets = f.sets;
  const int jobs =
      f.jobs > 0 ? f.jobs : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<SweepCase> cases;
  try {
    const SweepPeaks peaks = peak_torques(base);
    cases = f.cases == "small" ? small_cases(f.seed, peaks) : standard_cases(f.seed, peaks);
    for (const SweepCase& c : cases) {  // one faulty case of each mode checks the faults' settings
      if (c.index < 2 && !c.faults.empty()) (void)case_params(base, c);
    }
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    std::cerr << "rfdi sweep: " << what << (what.empty() || what.back() != '\n' ? "\n" : "");
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "rfdi sweep: " << e.what() << "\n";
    return 1;
  }
  try {
    std::filesystem::create_directories(f.out);
  } catch (const std::exception& e) {
    std::cerr << "rfdi sweep: cannot create " << f.out << ": " << e.what() << "\n";
    return 1;
  }
  std::fprintf(stderr, "rfdi sweep: %zu %s cases, seed %llu, %d jobs\n", cases.size(),
               f.cases.c_str(), static_cast<unsigned long long>(f.seed), jobs);
  try {
    Progress progress(cases.size(), t0);
    const std::vector<CaseResult> results = run_all(base, cases, jobs, progress);
    const SweepSummary summary = summarize(cases, results);
    const SweepInfo info{command_line(argc, argv), f.label, f.cases, f.seed, jobs, since(t0)};
    write_file_atomically(f.out + "/cases.csv", cases_csv(cases, results));
    write_file_atomically(f.out + "/summary.json", summary_json(summary, info));
    write_file_atomically(f.out + "/summary.md", summary_markdown(summary, info));
    int met = 0;
    for (const auto& t : summary.targets) met += t.met;
    std::fprintf(stderr,
                 "rfdi sweep: %zu cases in %.1f s, %d of %zu targets met; wrote "
                 "%s/{cases.csv,summary.json,summary.md}\n",
                 cases.size(), info.wall_s, met, summary.targets.size(), f.out.c_str());
    return 0;
  } catch (const ConfigError& e) {
    std::cerr << "rfdi sweep: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "rfdi sweep: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace rfdi
