// The operator's console: `rfdi alerts [--follow]` lists the supervisor's alerts (transient-local,
// so alerts raised before it started are shown), `rfdi ack ID` acknowledges one and waits until
// the supervisor confirms it.
#pragma once

#include <cstdint>
#include <string>

namespace rfdi {

struct ConsoleFlags {
  int domain = 0;
  std::string profile;
  bool follow = false;
  double wait_s = 3.0;  // discovery and history wait
  uint64_t id = 0;
  std::string who;
};

int show_alerts(const ConsoleFlags& f);
int acknowledge_alert(const ConsoleFlags& f);

}  // namespace rfdi
