// The operator's console: `rfdi alerts [--follow]` lists the supervisor's alerts (transient-local,
// so alerts raised before it started are shown), `rfdi ack ID` acknowledges one and waits until
// the supervisor confirms it, `rfdi inject --fault SPEC` has the running plant apply a fault and
// prints its answer.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace rfdi {

struct ConsoleFlags {
  int domain = 0;
  std::string profile;
  bool follow = false;
  double wait_s = 3.0;  // discovery and history wait
  uint64_t id = 0;
  std::string who;
  std::string fault;                 // inject: the --fault SPEC
  std::vector<std::string> configs;  // inject: the configuration the spec's defaults come from
  std::string security_dir;          // DDS Security credentials ("" = none)
  std::string identity = "operator"; // whose credentials in it
};

int show_alerts(const ConsoleFlags& f);
int acknowledge_alert(const ConsoleFlags& f);
// Exit status: 0 applied, 1 refused or no plant answered, 2 a malformed spec.
int inject_fault(const ConsoleFlags& f);

}  // namespace rfdi
