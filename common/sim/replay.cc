#include "common/sim/replay.h"

#include <algorithm>

#include "common/sim/simulation.h"

namespace rfdi {

bool same_command(const AccommodationCommand& a, const AccommodationCommand& b, int n) {
  if (a.apply_step != b.apply_step || a.stop != b.stop || a.time_scale != b.time_scale) return false;
  for (int i = 0; i < n; ++i) {
    if (a.joint[i] != b.joint[i] || a.probe_torque[i] != b.probe_torque[i]) return false;
  }
  return true;
}

namespace {

// What the torque topic carries of the accommodation in force: the joint actions and the stop.
bool same_in_force(const AccommodationCommand& a, const AccommodationCommand& b, int n) {
  if (a.stop != b.stop) return false;
  for (int i = 0; i < n; ++i) {
    if (a.joint[i] != b.joint[i]) return false;
  }
  return true;
}

// Equal value for value (bit for bit but for the sign of zero).
bool same(const Vec& a, const Vec& b) { return a.size() == b.size() && (a.array() == b.array()).all(); }

}  // namespace

Replay::Replay(const SystemParams& p)
    : p_(p), n_(static_cast<int>(p.plant.q0.size())), eval_(p_) {
  model_ = make_estimator_model(p_);
  est_ = std::make_unique<Estimators>(*model_, p_);
  ref_.q = ref_.dq = ref_.ddq = Vec::Zero(n_);
}

ReplayStepView Replay::step(const RecordedStep& r) {
  const JointSample& s = r.sample;
  // The estimators as Simulation steps them; the replay's commands go to a controller that is
  // not there: what it would hold in force is compared with what the recorded one held.
  est_->step(s, [&](const AccommodationCommand& c) { in_force_ = c; });
  const SupervisorStep& sup = est_->supervised();
  if (sup.command) commands_.push_back({est_->issued(), s.k, *sup.command});
  if (in_force_step_ < 0 && !same_in_force(in_force_, r.in_force, n_)) in_force_step_ = s.k;
  // Scored as the run was: the recorded truth, reference and accommodation in force (what the
  // arm did), the replay's detections, signatures and responses.
  ref_.q = r.q_ref;
  eval_.add(s, r.truth, ref_, est_->detection(), est_->signature(), est_->supervisor().responses(),
            r.in_force);
  compare(r);
  ++replayed_;
  last_k_ = s.k;
  steps_at_.push_back(s.k);
  return {r, est_->detection(), est_->signature(), est_->supervisor(), est_->detector()};
}

void Replay::compare(const RecordedStep& r) {
  if (r.has_residual) {
    ++match_.residuals;
    match_.residuals_equal += same(r.eps, est_->detection().eps);
  }
  if (r.has_signature) {
    const Signature& a = r.signature;
    const Signature& b = est_->signature();
    ++match_.signatures;
    match_.signatures_equal += a.active == b.active && same(a.zeta_hat, b.zeta_hat) &&
                               same(a.zeta_tau, b.zeta_tau) && same(a.e, b.e);
  }
}

Divergence Replay::divergence(const std::vector<IssuedCommand>& recorded_all) const {
  Divergence d;
  // Only what was decided by the last replayed step counts on either side (a cut recording).
  std::vector<IssuedCommand> recorded;
  for (const auto& c : recorded_all) {
    if (c.decided_step <= last_k_) recorded.push_back(c);
  }
  const size_t both = std::min(recorded.size(), commands_.size());
  size_t i = 0;
  while (i < both && recorded[i].decided_step == commands_[i].decided_step &&
         same_command(recorded[i].cmd, commands_[i].cmd, n_)) {
    ++i;
  }
  int64_t from = -1;
  if (i < recorded.size() || i < commands_.size()) {
    d.command = static_cast<uint32_t>(i + 1);
    if (i < recorded.size()) {
      d.recorded_decided = recorded[i].decided_step;
      d.recorded_effective = recorded[i].cmd.apply_step;
      from = d.recorded_effective;
    }
    if (i < commands_.size()) {
      d.replayed_decided = commands_[i].decided_step;
      d.replayed_effective = commands_[i].cmd.apply_step;
      from = from < 0 ? d.replayed_effective : std::min(from, d.replayed_effective);
    }
  }
  d.in_force_step = in_force_step_;
  if (in_force_step_ >= 0) from = from < 0 ? in_force_step_ : std::min(from, in_force_step_);
  // A command that would take effect after the last replayed step changed no measurement.
  if (from >= 0 && from <= last_k_) {
    d.from_step = from;
    d.steps = static_cast<int64_t>(steps_at_.end() -
                                   std::lower_bound(steps_at_.begin(), steps_at_.end(), from));
  }
  return d;
}

}  // namespace rfdi
