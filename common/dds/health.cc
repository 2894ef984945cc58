#include "common/dds/health.h"

#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>

#include "common/dds/names.h"
#include "common/dds/translate.h"
#include "idl/rfdiPubSubTypes.h"

namespace rfdi::dds {

const char* service_state_name(msg::ServiceState s) {
  switch (s) {
    case msg::STARTING: return "starting";
    case msg::READY: return "ready";
    case msg::RUNNING: return "running";
    case msg::FINISHED: return "finished";
    case msg::SHUTTING_DOWN: return "stopping";
    case msg::FAILED: return "failed";
  }
  return "?";
}
namespace {

// Resident set size from /proc/self/statm (pages), in kB; 0 if it cannot be read.
uint64_t resident_kb() {
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return 0;
  unsigned long long size = 0, resident = 0;
  const int n = std::fscanf(f, "%llu %llu", &size, &resident);
  std::fclose(f);
  return n == 2 ? resident * static_cast<uint64_t>(sysconf(_SC_PAGESIZE)) / 1024 : 0;
}

std::string host_name() {
  char buf[64] = {};
  gethostname(buf, sizeof buf - 1);
  return buf;
}

}  // namespace

const std::string& HealthMonitor::this_host() {
  static const std::string host = host_name();
  return host;
}

bool HealthMonitor::process_gone(uint32_t pid) {
  if (pid == 0) return false;
  return kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;
}

namespace {
std::atomic<long> running_minflt{-1};  // ru_minflt when the process first said RUNNING
}  // namespace

long minor_faults_since_running() {
  const long at = running_minflt.load();
  if (at < 0) return -1;
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_minflt - at;
}

HealthWriter::HealthWriter(Node& node, const std::string& name, double period_s, double streaming_period_s)
    : writer_(node.writer<msg::HeartbeatPubSubType>(topic::kHealth, profile::kHealthWriter)),
      period_(std::chrono::nanoseconds(static_cast<int64_t>(period_s * 1e9))),
      streaming_period_(std::chrono::nanoseconds(static_cast<int64_t>(streaming_period_s * 1e9))) {
  beat_.name(name);
  beat_.pid(static_cast<uint32_t>(getpid()));
  beat_.host(HealthMonitor::this_host());
  beat_.state(msg::STARTING);
  beat_.last_step(-1);
}

void HealthWriter::tick(Clock::time_point now, bool force) {
  if (!force && beat_.state() == sent_state_ && until_due(now).count() > 0) return;
  last_ = now;
  sent_state_ = beat_.state();
  // What `rfdi top` shows of the process itself (getrusage: two system calls a period).
  rusage ru{};
  if (getrusage(RUSAGE_SELF, &ru) == 0) {
    beat_.cpu_s(static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec));
    long unset = -1;
    if (beat_.state() == msg::RUNNING) running_minflt.compare_exchange_strong(unset, ru.ru_minflt);
  }
  if (now - rss_read_ >= std::chrono::seconds(1)) {  // a file read: once a second is enough
    rss_read_ = now;
    beat_.rss_kb(resident_kb());
  }
  beat_.undecodable(undecodable_samples().load());
  if (outbox_ == nullptr) {
    writer_->write(&beat_);
  } else {
    outbox_->post([w = writer_, b = beat_]() mutable { w->write(&b); });
  }
}

std::chrono::nanoseconds HealthWriter::until_due(Clock::time_point now) const {
  const Clock::time_point due = next_heartbeat(last_, streamed_, period_, streaming_period_);
  return std::max(std::chrono::nanoseconds(0), std::chrono::duration_cast<std::chrono::nanoseconds>(due - now));
}

HealthMonitor::HealthMonitor(Node& node, Clock::duration timeout, const WireBounds& bounds)
    : reader_(node.reader<msg::HeartbeatPubSubType>(topic::kHealth, profile::kHealthReader)),
      watch_(this_host(), timeout, &HealthMonitor::process_gone),
      bounds_(bounds) {}

Clock::duration HealthMonitor::update(Clock::time_point now,
                                      const std::function<void(const std::string&)>& on_reject) {
  const auto before = watch_.discounted();
  watch_.begin(now);
  drain_info(reader_, buf_, [&](const msg::Heartbeat& h, const fdds::SampleInfo& info) {
    const std::string why = check(h, bounds_);
    if (!why.empty()) {
      ++malformed_;
      if (on_reject) on_reject(why);
      return;
    }
    const std::string bad = watch_.beat(h, participant_of(info), now);
    if (!bad.empty() && on_reject) on_reject(bad);
  });
  return watch_.discounted() - before;
}

}  // namespace rfdi::dds
