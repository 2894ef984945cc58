#include "services/common/service.h"

#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <iostream>
#include <thread>

#include "common/config/config.h"
#include "common/dds/health.h"
#include "common/dds/names.h"
#include "common/dds/node.h"
#include "common/util/realtime.h"
#include "services/common/log.h"

namespace rfdi {

void add_config_flags(CLI::App& app, ConfigFlags& f, bool dds) {
  app.add_option("--config", f.configs, "Configuration file (text protobuf); repeatable, later wins")
      ->check(CLI::ExistingFile);
  app.add_option("--set", f.sets, "Override one field: PATH=VALUE (repeatable)");
  app.add_option("--fault", f.faults,
                 "Inject a fault: joint=N,type=free_swinging|locked|ramp|saturated[,onset=S]"
                 "[,slope=X][,tau_max=X] (repeatable; replaces the configured faults)");
  app.add_option("--model-mismatch", f.mismatches,
                 "Scale a true plant parameter: NAME=FACTOR, NAME in p1 p2 p3 fd1 fd2 fs1 fs2");
  app.add_option("--noise-scale", f.noise_scale, "Scale sensor noise and quantization")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", f.seed, "Random seed")->check(CLI::NonNegativeNumber);
  app.add_option("--duration", f.duration, "Run length, s")->check(CLI::PositiveNumber);
  if (dds) {
    app.add_option("--domain", f.domain, "DDS domain id (0-232; overrides dds.domain)")
        ->check(CLI::Range(0, 232));
    app.add_option("--profile", f.profile,
                   "Fast DDS XML profile file (overrides dds.profile_file; default: the built-in deploy/dds/local.xml)")
        ->check(CLI::ExistingFile);
    app.add_option("--mode", f.mode, "lockstep or realtime (overrides run.mode)");
    app.add_option("--secure", f.security_dir,
                   "DDS Security credentials directory (overrides dds.security_dir; "
                   "deploy/security/make-credentials.sh makes one)");
  }
}

namespace {

// A flag's number as the configuration reads it: every digit (std::to_string would make 1e-7 a
// 0), and nan or inf as such, for the checker to reject by name.
std::string exact(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

// A number flag given on the command line: anything but the "not given" value -1, NaN included
// (CLI11's range checks let NaN through; the configuration's bounds then name it).
bool given(double x) { return x != -1; }

}  // namespace

SystemParams load_config(const ConfigFlags& f, config::Config* merged) {
  ConfigBuilder b;
  for (const auto& c : f.configs) b.add_file(c);
  for (const auto& s : f.sets) b.set(s);
  for (const auto& m : f.mismatches) b.add_mismatch(m);
  if (given(f.noise_scale)) b.set("plant.sensors.noise_scale=" + exact(f.noise_scale), "--noise-scale");
  if (given(f.duration)) b.set("run.duration_s=" + exact(f.duration), "--duration");
  if (f.seed >= 0) b.set("run.seed=" + std::to_string(f.seed), "--seed");
  if (f.domain >= 0) b.set("dds.domain=" + std::to_string(f.domain), "--domain");
  if (!f.profile.empty()) b.set("dds.profile_file=" + f.profile, "--profile");
  if (!f.mode.empty()) b.set("run.mode=" + f.mode, "--mode");
  if (!f.security_dir.empty()) b.set("dds.security_dir=" + f.security_dir, "--secure");
  for (const auto& x : f.faults) b.add_fault(x);
  SystemParams p = b.build();
  if (merged != nullptr) *merged = b.config();
  return p;
}

namespace {
config::Config& loaded_config() {
  static config::Config c;
  return c;
}
}  // namespace

const config::Config& service_config() { return loaded_config(); }

sigset_t block_stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  return set;
}

int service_main(int argc, char** argv, const std::string& name,
                 const std::function<void(CLI::App&)>& extra, const ServiceFactory& make) {
  CLI::App app{"rfdi-" + name + ": the " + name + " service of rfdi"};
  ConfigFlags flags;
  std::string log_json;
  add_config_flags(app, flags, true);
  app.add_option("--log-json", log_json, "Also write the log here, one JSON object per line");
  if (extra) extra(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  SystemParams p;
  try {
    p = load_config(flags, &loaded_config());
  } catch (const ConfigError& e) {
    std::string what = e.what();
    if (!what.empty() && what.back() == '\n') what.pop_back();
    std::cerr << "rfdi-" << name << ": " << what << "\n";
    return 2;
  }
  // Signals go to one thread, which asks the service to stop; every other thread (Fast DDS's
  // included, created later) has them blocked.
  const sigset_t set = block_stop_signals();
  std::shared_ptr<spdlog::logger> log;
  try {
    log = make_logger(name, log_json);
  } catch (const std::exception& e) {
    std::cerr << "rfdi-" << name << ": " << e.what() << "\n";
    return 2;
  }
  // Realtime: every service scheduled as realtime { } says, before any thread of theirs (Fast
  // DDS's included) exists: the loop's plant and controller at `priority`, the services that watch
  // them at `watch_priority`. All of them at SCHED_FIFO, not only the loop's pair: a thread at
  // SCHED_FIFO that waits on a Fast DDS shared-memory port lock held by a normal-class one can
  // keep it from running to release it. Lockstep: only the CPUs (the pair's chain on one CPU, the
  // watchers on another; README "CPU per step").
  {
    RealtimeParams rp = p.realtime;
    if (name != dds::service::kPlant && name != dds::service::kController) {
      rp.priority = rp.watch_priority;
      rp.cpus = rp.watch_cpus;
    }
    if (p.mode != RunMode::kRealtime) {
      rp.fifo = false;
      rp.lock_memory = false;
    }
    if (p.mode == RunMode::kRealtime || !rp.cpus.empty()) {
      const RealtimeOutcome rt = apply_realtime(rp);
      const char* mode = p.mode == RunMode::kRealtime ? "realtime" : "lockstep";
      for (const auto& r : rt.refused) log->warn("{}: not permitted: {}", mode, r);
      log->info("{} scheduling: {}", mode, rt.describe());
    }
  }
  std::unique_ptr<Service> svc;
  try {
    svc = make(p, log, app);
  } catch (const std::invalid_argument& e) {
    log->error("bad configuration: {}", e.what());
    return 2;
  } catch (const std::exception& e) {
    log->error("cannot start: {}", e.what());
    return 1;
  }
  std::atomic<bool> done{false};
  std::thread signals([&] {
    int sig = 0;
    sigwait(&set, &sig);
    if (!done.load()) {
      log->info("{} received: stopping", sig == SIGINT ? "SIGINT" : "SIGTERM");
      svc->stop();
    }
  });
  int status = 1;
  try {
    status = svc->run();
  } catch (const std::exception& e) {
    log->error("failed: {}", e.what());
    status = 1;
  }
  // Wake the signal thread if no signal came.
  done.store(true);
  pthread_kill(signals.native_handle(), SIGTERM);
  signals.join();
  rusage ended{};
  getrusage(RUSAGE_SELF, &ended);
  // Faults counted from the first RUNNING heartbeat: start-up's own (discovery mapping the peers'
  // shared-memory segments, threads made) are not the loop's.
  log->info("memory: peak RSS {} MiB; minor page faults while running: {}; major page faults: {}",
            (ended.ru_maxrss + 512) / 1024, dds::minor_faults_since_running(), ended.ru_majflt);
  svc.reset();
  log->info("exit status {}", status);
  return status;
}

}  // namespace rfdi
