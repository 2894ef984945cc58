#include "common/dds/health.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include "common/dds/names.h"
#include "common/dds/translate.h"
#include "idl/rfdiPubSubTypes.h"

namespace rfdi::dds {
namespace {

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

HealthWriter::HealthWriter(Node& node, const std::string& name, double period_s)
    : writer_(node.writer<msg::HeartbeatPubSubType>(topic::kHealth, profile::kHealthWriter)),
      period_(std::chrono::nanoseconds(static_cast<int64_t>(period_s * 1e9))) {
  beat_.name(name);
  beat_.pid(static_cast<uint32_t>(getpid()));
  beat_.host(HealthMonitor::this_host());
  beat_.state(msg::STARTING);
  beat_.last_step(-1);
}

void HealthWriter::tick(Clock::time_point now, bool force) {
  if (!force && now - last_ < period_) return;
  last_ = now;
  if (outbox_ == nullptr) {
    writer_->write(&beat_);
  } else {
    outbox_->post([w = writer_, b = beat_]() mutable { w->write(&b); });
  }
}

std::chrono::nanoseconds HealthWriter::until_due(Clock::time_point now) const {
  return std::max(std::chrono::nanoseconds(0),
                  std::chrono::duration_cast<std::chrono::nanoseconds>(last_ + period_ - now));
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
