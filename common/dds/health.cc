#include "common/dds/health.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include "common/dds/names.h"
#include "idl/rfdiPubSubTypes.h"

namespace rfdi::dds {
namespace {

std::string this_host() {
  char buf[64] = {};
  gethostname(buf, sizeof buf - 1);
  return buf;
}

}  // namespace

bool HealthMonitor::process_gone(const Peer& p) {
  static const std::string host = this_host();
  if (p.last.host().to_string() != host || p.last.pid() == 0) return false;
  return kill(static_cast<pid_t>(p.last.pid()), 0) != 0 && errno == ESRCH;
}

HealthWriter::HealthWriter(Node& node, const std::string& name, double period_s)
    : writer_(node.writer<msg::HeartbeatPubSubType>(topic::kHealth, profile::kHealthWriter)),
      period_(std::chrono::nanoseconds(static_cast<int64_t>(period_s * 1e9))) {
  beat_.name(name);
  beat_.pid(static_cast<uint32_t>(getpid()));
  beat_.host(this_host());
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

HealthMonitor::HealthMonitor(Node& node)
    : reader_(node.reader<msg::HeartbeatPubSubType>(topic::kHealth, profile::kHealthReader)) {}

Clock::duration HealthMonitor::update(Clock::time_point now) {
  Clock::duration stall{0};
  if (wake_by_ != Clock::time_point{} && now - wake_by_ > std::chrono::milliseconds(5)) {
    stall = now - wake_by_;
    for (auto& [name, p] : peers_) p.seen += stall;
  }
  wake_by_ = {};
  drain(reader_, buf_, [&](const msg::Heartbeat& h) {
    Peer& p = peers_[h.name().to_string()];
    p.last = h;
    p.seen = now;
  });
  return stall;
}

const HealthMonitor::Peer* HealthMonitor::peer(const std::string& name) const {
  auto it = peers_.find(name);
  return it == peers_.end() ? nullptr : &it->second;
}

}  // namespace rfdi::dds
