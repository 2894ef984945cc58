// Start-up and run-time helpers every service loop shares.
#pragma once

#include <string>
#include <vector>

#include "common/config/system_params.h"
#include "common/dds/health.h"
#include "common/dds/names.h"
#include "common/dds/translate.h"
#include "common/rules/step_join.h"
#include "common/util/histogram.h"
#include "services/common/log.h"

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



// How long a peer may be silent before it is lost: dds.service_timeout_ms in realtime; in
// lockstep, where nothing is paced and a loaded machine may stall a process for a while, at
// least 2 s.
inline std::chrono::nanoseconds lost_after(const SystemParams& p) {
  const auto t = std::chrono::nanoseconds(static_cast<int64_t>(p.service_timeout_s * 1e9));
  return p.mode == RunMode::kRealtime ? t : std::max<std::chrono::nanoseconds>(t, std::chrono::seconds(2));
}

// A service's heartbeat period: dds.heartbeat_period_ms in realtime. In lockstep, where a peer is
// lost only after lost_after() (at least 2 s), the streaming period for every service (100 ms:
// 20 beats in the timeout rather than 200), never above a twentieth of that timeout.
inline double heartbeat_period(const SystemParams& p) {
  if (p.mode == RunMode::kRealtime) return p.heartbeat_period_s;
  const double twentieth = std::chrono::duration<double>(lost_after(p)).count() / 20;
  return std::max(p.heartbeat_period_s, std::min(p.streaming_heartbeat_period_s, twentieth));
}

// How the estimators (detector, identifier, supervisor) are woken: in the receive thread, at
// once, in both modes. Lockstep: the controller waits for them (their hand-over to a thread of
// their own was a quarter of the system's CPU time). Realtime: the sample has woken the receive
// thread anyway, and a poll every millisecond was one wake-up more a step in each of the three;
// with the watchers pinned below the loop's pair, 20 s runs took 5-8 % less CPU a step this way
// (README, "CPU per step").
inline dds::Dispatch estimator_dispatch() { return dds::Dispatch::receive_thread(); }

// The profile of a stream reader that feeds a service's step (not the recorder's). Lockstep:
// stream_reader, reliable, since every step waits for its sample. Realtime:
// realtime_stream_reader, best effort: a sample repaired a heartbeat (50 ms) later is 50 steps
// late and useless to a 1 kHz loop, which resynchronises to the newest step after a gap anyway;
// the writers stay reliable, so the recorder's reliable readers still get every sample and the
// report counts what any service lost. Measured: 11 % less CPU a step with every stream reader
// best effort (README, "CPU per step").
// `lockstep_profile`: the reader's profile in lockstep (the supervisor's state watch has its own).
inline const char* input_stream_reader(const SystemParams& p,
                                       const char* lockstep_profile = dds::profile::kStreamReader) {
  return p.mode == RunMode::kRealtime ? dds::profile::kRealtimeStreamReader : lockstep_profile;
}

// The DDS Security of a service: its own identity (its name) in dds.security_dir, if set.
inline dds::Security security_of(const SystemParams& p, const char* service) {
  return {p.dds_security_dir, service};
}

// What a sample of this run may hold (joints, steps), for the translators.
inline dds::WireBounds wire_bounds(const SystemParams& p) {
  return {static_cast<int>(p.plant.q0.size()), p.steps};
}

// How fast the run's steps may come (the join's plausibility check).
inline StepPace run_pace(const SystemParams& p) {
  return step_pace(p.steps, p.dt, p.mode == RunMode::kRealtime);
}

// The steady clock in seconds (the joins' time argument).
inline double steady_s() {
  return std::chrono::duration<double>(dds::Clock::now().time_since_epoch()).count();
}

// Where the run is, by the plant's own heartbeat (its pid and participant bound by the
// HealthMonitor), for the join's plausibility check of a stream's first sample (a service that
// joins a running system).
template <typename Join>
void refer_to_plant(Join& join, const dds::HealthMonitor& m) {
  const auto* p = m.peer(dds::service::kPlant);
  if (p == nullptr || p->last.last_step() < 0) return;
  join.set_reference(p->last.last_step(), std::chrono::duration<double>(p->seen.time_since_epoch()).count());
}

// Takes every sample waiting on a step stream into stream I of `join`: from its owner's
// participant only (and each such sample is the owner's sign of life: PeerWatch::heard_from),
// translated (parse(m, tmp) returns the translator's reason), at a plausible step. Each rejected
// sample is counted in `rejects`, with the reason. Returns how many were taken into the join.
template <size_t I, typename Join, typename M, typename T, typename Parse>
int take_step(dds::fdds::DataReader* r, M& buf, T& tmp, Join& join, dds::PeerWatch& peers,
              const char* owner, RejectLog& rejects, Parse&& parse) {
  const auto at = dds::Clock::now();
  const double now = std::chrono::duration<double>(at.time_since_epoch()).count();
  int taken = 0;
  dds::drain_info(r, buf, [&](const M& m, const dds::fdds::SampleInfo& info) {
    std::string why = peers.heard_from(owner, dds::participant_of(info), at);
    if (why.empty()) why = parse(m, tmp);
    if (why.empty()) why = join.template put<I>(m.k(), tmp, now);
    if (!why.empty()) return rejects.reject(m.k(), why);
    ++taken;
  });
  return taken;
}

}  // namespace rfdi
