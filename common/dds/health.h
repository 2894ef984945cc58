// Heartbeats on rfdi/health: every service publishes one every dds.heartbeat_period_ms from its
// loop (so a stuck loop falls silent too), and anyone can watch them. Time is an argument.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>

#include "common/dds/node.h"
#include "idl/rfdi.h"

namespace rfdi::dds {

using Clock = std::chrono::steady_clock;

class HealthWriter {
 public:
  HealthWriter(Node& node, const std::string& name, double period_s);

  // What the next heartbeat says; change freely, it is sent by tick().
  msg::Heartbeat& beat() { return beat_; }
  // Publishes if a period has passed since the last one, or now if `force`.
  void tick(Clock::time_point now, bool force = false);
  // Time until the next heartbeat is due (for the loop's wait).
  [[nodiscard]] std::chrono::nanoseconds until_due(Clock::time_point now) const;

 private:
  fdds::DataWriter* writer_;
  msg::Heartbeat beat_;
  std::chrono::nanoseconds period_;
  Clock::time_point last_{};
};

// Watches the heartbeats of other services.
class HealthMonitor {
 public:
  struct Peer {
    msg::Heartbeat last;
    Clock::time_point seen{};
    bool lost = false;  // declared lost (latched until it beats again)
  };
  explicit HealthMonitor(Node& node);
  // Takes the waiting heartbeats.
  void update(Clock::time_point now);
  // The watcher itself did not run for `gap` (its own loop stalled, e.g. the machine or the VM
  // paused): the peers' silence over that time says nothing about them, so it is not counted.
  void credit(Clock::duration gap) {
    for (auto& [name, p] : peers_) p.seen += gap;
  }
  [[nodiscard]] const Peer* peer(const std::string& name) const;
  // True if the peer runs on this host and its process no longer exists: a crash seen at once,
  // without waiting for its heartbeat to time out.
  [[nodiscard]] static bool process_gone(const Peer& p);
  [[nodiscard]] const std::map<std::string, Peer>& peers() const { return peers_; }
  std::map<std::string, Peer>& peers() { return peers_; }

 private:
  fdds::DataReader* reader_;
  msg::Heartbeat buf_;
  std::map<std::string, Peer> peers_;
};

}  // namespace rfdi::dds
