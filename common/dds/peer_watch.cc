#include "common/dds/peer_watch.h"

#include <algorithm>
#include <string>

namespace rfdi::dds {

PeerWatch::PeerWatch(std::string host, Clock::duration timeout, ProcessGone gone)
    : host_(std::move(host)), timeout_(timeout), gone_(std::move(gone)) {}

void PeerWatch::begin(Clock::time_point now) {
  if (last_begin_ != Clock::time_point{} && now - last_begin_ > stall_limit()) {
    const auto stall = now - last_begin_;
    for (auto& [name, p] : peers_) {
      p.seen += stall;
      p.alive += stall;
    }
    if (last_heard_ != Clock::time_point{}) last_heard_ += stall;
    discounted_ += stall;
  }
  last_begin_ = now;
}

std::string PeerWatch::check_source(const char* owner, const ParticipantId& from) const {
  auto it = peers_.find(owner);
  if (it == peers_.end() || it->second.participant == from) return {};
  return std::string("not from the ") + owner + "'s participant";
}

std::string PeerWatch::heard_from(const char* owner, const ParticipantId& from, Clock::time_point now) {
  std::string why = check_source(owner, from);
  auto it = peers_.find(owner);
  if (why.empty() && it != peers_.end()) {
    it->second.alive = std::max(it->second.alive, now);
    last_heard_ = std::max(last_heard_, now);
  }
  return why;
}

std::string PeerWatch::beat(const msg::Heartbeat& h, const ParticipantId& from, Clock::time_point now) {
  const std::string name = h.name().to_string();
  auto it = peers_.find(name);
  if (it == peers_.end()) {
    peers_[name] = Peer{h, from, now, now, false};
    last_heard_ = std::max(last_heard_, now);
    return {};
  }
  Peer& p = it->second;
  const bool same = h.pid() == p.last.pid() && h.host() == p.last.host() && from == p.participant;
  if (!same && p.last.pid() != 0) {
    const bool bound_gone = local(p.last) && gone_(p.last.pid());
    const bool bound_silent = now - p.alive > timeout_;
    if (!bound_gone && !bound_silent) {
      ++rejected_;
      return "a heartbeat naming " + name + " from pid " + std::to_string(h.pid()) + " on " +
             h.host().to_string() + ", while " + name + " is pid " + std::to_string(p.last.pid()) +
             " on " + p.last.host().to_string();
    }
    pending_.push_back({Event::kRestarted, name,
                        "pid " + std::to_string(h.pid()) + " on " + h.host().to_string() +
                            " (was pid " + std::to_string(p.last.pid()) + ")"});
  }
  p.last = h;
  p.participant = from;
  p.seen = now;
  p.alive = std::max(p.alive, now);
  last_heard_ = std::max(last_heard_, now);
  if (p.lost && (h.state() == msg::READY || h.state() == msg::RUNNING)) {
    p.lost = false;
    pending_.push_back({Event::kRecovered, name, "pid " + std::to_string(h.pid())});
  }
  return {};
}

void PeerWatch::watch(const std::vector<std::string>& names, Clock::time_point now, bool check_pids,
                      std::vector<Event>& events) {
  if (watch_start_ == Clock::time_point{}) watch_start_ = now;
  for (const auto& name : names) {
    auto it = peers_.find(name);
    if (it == peers_.end()) {
      // Never seen: lost once the watch has run for a while without a heartbeat from it. Longer
      // than the timeout: the plant starts the run once it has seen everyone, and discovery
      // between two other services may take a little longer than that.
      if (now - watch_start_ <= std::max<Clock::duration>(timeout_, kFirstSightGrace)) continue;
      Peer& p = peers_[name];
      p.lost = true;
      p.seen = p.alive = now;
      events.push_back({Event::kLost, name, "no heartbeat seen"});
      continue;
    }
    Peer& p = it->second;
    if (p.lost) continue;
    // A peer that said it was done (its run finished, or it was told to stop) left on purpose.
    if (p.last.state() == msg::FINISHED || p.last.state() == msg::SHUTTING_DOWN) continue;
    std::string why;
    if (check_pids && local(p.last) && p.last.pid() != 0 && gone_(p.last.pid())) {
      why = "its process " + std::to_string(p.last.pid()) + " is gone";
    } else if (now - p.alive > timeout_ && (heard_since(p.alive + timeout_ / 2) ||
                                            now - p.alive > kSharedSilenceLimit)) {
      why = "silent for " +
            std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(now - p.alive).count()) +
            " ms";
    }
    if (why.empty()) continue;
    p.lost = true;
    events.push_back({Event::kLost, name, why});
  }
}

bool PeerWatch::declare_lost(const std::string& name) {
  Peer& p = peers_[name];
  if (p.lost) return false;
  p.lost = true;
  return true;
}

void PeerWatch::take_events(std::vector<Event>& out) {
  out.insert(out.end(), pending_.begin(), pending_.end());
  pending_.clear();
}

const PeerWatch::Peer* PeerWatch::peer(const std::string& name) const {
  auto it = peers_.find(name);
  return it == peers_.end() ? nullptr : &it->second;
}

}  // namespace rfdi::dds
