// Start-up and run-time helpers every service loop shares.
#pragma once

#include <string>
#include <vector>

#include "common/dds/health.h"
#include "common/dds/names.h"
#include "common/config/system_params.h"
#include "common/util/histogram.h"

namespace rfdi {

// The services (other than `self`) whose latest heartbeat is not yet READY or later, joined by
// ", "; "" when every one is.
inline std::string peers_not_ready(const dds::HealthMonitor& m, const std::string& self) {
  std::string missing;
  for (const char* name : dds::service::kAll) {
    if (self == name) continue;
    const auto* p = m.peer(name);
    if (p == nullptr || p->last.state() == msg::STARTING) {
      missing += (missing.empty() ? "" : ", ") + std::string(name);
    }
  }
  return missing;
}

inline void fill_period_stats(msg::Heartbeat& b, const PeriodHistogram& h) {
  b.period_p50_us(h.quantile(0.5));
  b.period_p99_us(h.quantile(0.99));
  b.period_max_us(h.max());
}


}  // namespace rfdi

namespace rfdi {

// How long a peer may be silent before it is lost: dds.service_timeout_ms in realtime; in
// lockstep, where nothing is paced and a loaded machine may stall a process for a while, at
// least 2 s.
inline std::chrono::nanoseconds lost_after(const SystemParams& p) {
  const auto t = std::chrono::nanoseconds(static_cast<int64_t>(p.service_timeout_s * 1e9));
  return p.mode == "realtime" ? t : std::max<std::chrono::nanoseconds>(t, std::chrono::seconds(2));
}

// How the estimators (detector, identifier, supervisor) are woken. Lockstep: in the receive
// thread, at once, since the controller waits for them (their hand-over to a thread of their own
// was a quarter of the system's CPU time). Realtime: a poll every millisecond, which the
// controller does not wait for; measured on the 2-vCPU machine, it took less CPU than the
// receive thread there (README, Measured).
inline dds::Dispatch estimator_dispatch(const SystemParams& p) {
  return p.mode == "realtime" ? dds::Dispatch::poll_every(std::chrono::milliseconds(1))
                              : dds::Dispatch::receive_thread();
}

}  // namespace rfdi
