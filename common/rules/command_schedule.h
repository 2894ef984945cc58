// When the supervisor's accommodation commands take effect, in one place for rfdi sim and the
// services (docs/design.md, "Timing"): a command decided at step k carries apply_step = k + L and is in
// force from that step on; commands apply in the order issued (seq 1, 2, ...), each the whole
// state the supervisor wants. The controller's copy must equal rfdi sim's step for step, which
// lockstep guarantees by computing step k only once the supervisor has processed k - L and every
// command it issued up to then has arrived (caught_up()).
//
// What a command stream off the wire may not do: repeat a sequence number (a transient-local
// replay: ignored), or jump more than kMaxSeqAhead past the last one received (a forged or
// corrupted number that would otherwise hold back every real command after it: rejected).
// No allocation after construction (up to kCapacity commands waiting).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/control/accommodation.h"
#include "common/util/samples.h"

namespace rfdi {

// The safe stop: every joint braked, the trajectory stopped; the rest of `in_force` kept.
[[nodiscard]] AccommodationCommand make_safe_stop(const AccommodationCommand& in_force, int n,
                                                  int64_t apply_step);

class CommandSchedule {
 public:
  static constexpr uint32_t kMaxSeqAhead = 64;
  static constexpr size_t kCapacity = 256;

  explicit CommandSchedule(int latency_steps) : latency_(latency_steps) { waiting_.reserve(kCapacity); }

  enum class Add { kNew, kRepeat, kRejected };
  // A command issued as number `seq` (1, 2, ...). kRejected sets `why`.
  Add add(uint32_t seq, const AccommodationCommand& cmd, std::string* why = nullptr);

  // Calls apply(seq, cmd) for every waiting command in force by step k (apply_step <= k), in the
  // order issued, and forgets them. Returns how many.
  template <typename F>
  int apply_due(int64_t k, F&& apply) {
    int n = 0;
    for (size_t i = 0; i < waiting_.size();) {
      if (waiting_[i].cmd.apply_step <= k && waiting_[i].seq == applied_ + 1) {
        applied_ = waiting_[i].seq;
        apply(waiting_[i].seq, waiting_[i].cmd);
        waiting_.erase(waiting_.begin() + static_cast<std::ptrdiff_t>(i));
        ++n;
        i = 0;  // the next in order may be earlier in the list
      } else {
        ++i;
      }
    }
    return n;
  }

  // Lockstep: may step k be computed? True once the supervisor's status has reached k - L and
  // every command it counts (status_commands) has been received.
  [[nodiscard]] bool caught_up(int64_t k, int64_t status_k, uint32_t status_commands) const {
    if (cut_off_ || k - latency_ < 0) return true;
    return status_k >= k - latency_ && received_ >= status_commands;
  }

  // Nothing received from now on applies (the controller has taken over with a safe stop).
  void cut_off() {
    cut_off_ = true;
    waiting_.clear();
  }
  [[nodiscard]] bool is_cut_off() const { return cut_off_; }
  [[nodiscard]] uint32_t received() const { return received_; }
  [[nodiscard]] uint32_t applied() const { return applied_; }
  [[nodiscard]] int latency() const { return latency_; }

 private:
  struct Waiting {
    uint32_t seq;
    AccommodationCommand cmd;
  };
  int latency_;
  std::vector<Waiting> waiting_;
  uint32_t received_ = 0;  // the highest seq received (commands arrive in order, reliably)
  uint32_t applied_ = 0;
  bool cut_off_ = false;
};

// The plant's command watchdog (realtime): a command that has not arrived by the next step's tick
// is a miss and the last torque is held; after `limit` misses in a row every joint is braked and
// the actuators commanded to zero, latched for the rest of the run.
class CommandWatchdog {
 public:
  explicit CommandWatchdog(int limit) : limit_(limit) {}
  // One step: whether its command came. Returns true on the step the watchdog trips.
  bool step(bool got, int64_t k);
  // Once tripped: the command actually applied (zero torque, every brake engaged).
  void enforce(TorqueCommand& cmd, int n) const;
  [[nodiscard]] bool tripped() const { return tripped_; }
  [[nodiscard]] int64_t tripped_at() const { return tripped_at_; }
  [[nodiscard]] uint64_t misses() const { return misses_; }
  [[nodiscard]] int consecutive() const { return consecutive_; }
  [[nodiscard]] uint64_t longest_run() const { return longest_; }
  [[nodiscard]] int64_t longest_run_end() const { return longest_end_; }
  [[nodiscard]] int limit() const { return limit_; }

 private:
  int limit_;
  int consecutive_ = 0;
  uint64_t misses_ = 0, longest_ = 0;
  int64_t longest_end_ = -1, tripped_at_ = -1;
  bool tripped_ = false;
};

}  // namespace rfdi
