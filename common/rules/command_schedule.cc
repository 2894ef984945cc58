#include "common/rules/command_schedule.h"

namespace rfdi {

AccommodationCommand make_safe_stop(const AccommodationCommand& in_force, int n, int64_t apply_step) {
  AccommodationCommand c = in_force;
  for (int i = 0; i < n; ++i) {
    c.joint[i] = JointAction::kBrake;
    c.probe_torque[i] = 0.0;
  }
  c.stop = true;
  c.apply_step = apply_step;
  return c;
}

CommandSchedule::Add CommandSchedule::add(uint32_t seq, const AccommodationCommand& cmd,
                                          std::string* why) {
  const auto reject = [&](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return Add::kRejected;
  };
  if (seq == 0) return reject("sequence number 0 (commands count from 1)");
  if (seq <= received_) {
    for (const auto& w : waiting_) {
      if (w.seq == seq) return Add::kRepeat;
    }
    if (seq <= applied_) return Add::kRepeat;
  }
  if (seq > received_ && seq - received_ > kMaxSeqAhead) {
    return reject("sequence number " + std::to_string(seq) + " is more than " +
                  std::to_string(kMaxSeqAhead) + " past the last one received (" +
                  std::to_string(received_) + ")");
  }
  if (cut_off_) return Add::kRepeat;  // heard, and deliberately not obeyed
  if (waiting_.size() >= kCapacity) return reject("more than " + std::to_string(kCapacity) + " commands waiting");
  waiting_.push_back({seq, cmd});
  if (seq > received_) received_ = seq;
  return Add::kNew;
}

bool CommandWatchdog::step(bool got, int64_t k) {
  if (got) {
    consecutive_ = 0;
    return false;
  }
  ++misses_;
  ++consecutive_;
  if (static_cast<uint64_t>(consecutive_) > longest_) {
    longest_ = static_cast<uint64_t>(consecutive_);
    longest_end_ = k;
  }
  if (consecutive_ >= limit_ && !tripped_) {
    tripped_ = true;
    tripped_at_ = k;
    return true;
  }
  return false;
}

void CommandWatchdog::enforce(TorqueCommand& cmd, int n) const {
  if (!tripped_) return;
  cmd.tau.setZero();
  for (int i = 0; i < n; ++i) cmd.brake[i] = true;
}

}  // namespace rfdi
