// What every rfdi process shares: the configuration flags of `rfdi sim` (--config, --set,
// --fault, --model-mismatch, --seed, --duration, --noise-scale) plus --domain, --profile,
// --mode and --secure; and the life of a service process: flags parsed, configuration loaded (status 2 and
// the loader's message if it is bad), SIGINT/SIGTERM mapped to Service::stop() by a signal thread,
// status 1 if the service fails.
#pragma once

#include <CLI/CLI.hpp>
#include <signal.h>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "common/config/rfdi_config.pb.h"
#include "common/config/system_params.h"

namespace rfdi {

struct ConfigFlags {
  std::vector<std::string> configs, sets, faults, mismatches;
  double noise_scale = -1, duration = -1;
  int64_t seed = -1;
  int domain = -1;
  std::string profile, mode, security_dir;
};

// Adds the configuration flags to `app`; `dds` adds --domain, --profile, --mode and --secure.
void add_config_flags(CLI::App& app, ConfigFlags& f, bool dds);
// Layers the configuration the flags name; `merged` (optional) receives the layered protobuf.
// Throws ConfigError.
[[nodiscard]] SystemParams load_config(const ConfigFlags& f, config::Config* merged = nullptr);
// In a service process: the layered configuration service_main loaded, set before the service
// is made (the recorder records it).
[[nodiscard]] const config::Config& service_config();

class Service {
 public:
  virtual ~Service() = default;
  // Runs until the work is done and stop() is called; returns the exit status.
  virtual int run() = 0;
  // Thread-safe.
  virtual void stop() = 0;
};

using ServiceFactory = std::function<std::unique_ptr<Service>(
    const SystemParams&, std::shared_ptr<spdlog::logger>, CLI::App&)>;

// Blocks SIGINT and SIGTERM in the calling thread, before any other starts (threads inherit the
// mask), and returns the set for the one thread that sigwait()s for them.
sigset_t block_stop_signals();

// main() of a service: `extra` may add service-specific flags before parsing.
int service_main(int argc, char** argv, const std::string& name,
                 const std::function<void(CLI::App&)>& extra, const ServiceFactory& make);

}  // namespace rfdi
