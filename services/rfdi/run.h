// `rfdi run`: the whole system as separate processes over Fast DDS. Writes the layered
// configuration once (RUN_DIR/config.pbtxt) and starts the six services on it, each logging JSON
// lines to RUN_DIR/<service>.log; the plant starts the scenario once every service is READY; the
// recorder writes the report and exits, and then every other service is stopped.
// If any service dies first, or on Ctrl-C, the others are stopped (SIGTERM, then SIGKILL after
// 3 s), the dead one is named, and the exit status is 1. Children die with rfdi run even if it is
// killed (PR_SET_PDEATHSIG). The Fast DDS shared-memory files the run created are removed.
#pragma once

#include "services/common/service.h"

namespace rfdi {

struct RunFlags {
  ConfigFlags config;
  std::string report, trace, record, run_dir, bin_dir;
  double linger_s = 2.0;
};

// Exit status: 0 success, 1 a service failed or the run was interrupted, 2 bad input.
int run_system(const RunFlags& f);

}  // namespace rfdi
