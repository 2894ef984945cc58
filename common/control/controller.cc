#include "common/control/controller.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rfdi {

std::string_view joint_action_name(JointAction a) {
  switch (a) {
    case JointAction::kTrack: return "track";
    case JointAction::kCut: return "cut";
    case JointAction::kBrake: return "brake";
    case JointAction::kCutBrake: return "cut_brake";
    case JointAction::kProbe: return "probe";
  }
  return "?";
}

Controller::Controller(const RobotModel& model, ControllerParams params)
    : model_(model), p_(std::move(params)), n_(model.dof()) {
  if (p_.kp.size() != n_ || p_.kd.size() != n_ || p_.torque_limit.size() != n_) {
    throw std::invalid_argument("controller: gains and limits need one value per joint");
  }
  ref_.q = ref_.dq = ref_.ddq = Vec::Zero(n_);
  out_.tau = Vec::Zero(n_);
}

void Controller::set_accommodation(const AccommodationCommand& cmd) {
  if (cmd.stop && !acc_.stop) stop_rate_ = std::max(scale_, 1e-9) / p_.stop_time_s;
  acc_ = cmd;
}

const TorqueCommand& Controller::step(const JointSample& s) {
  // Time scale: toward 0 at the stop rate, or toward the derate target at its rate.
  const double target = acc_.stop ? 0.0 : std::clamp(acc_.time_scale, 0.0, 1.0);
  const double rate = acc_.stop ? stop_rate_ : p_.time_scale_rate;
  const double prev = scale_;
  if (scale_ > target) scale_ = std::max(target, scale_ - rate * p_.dt);
  if (scale_ < target) scale_ = std::min(target, scale_ + rate * p_.dt);
  const double dscale = (scale_ - prev) / p_.dt;
  if (acc_.stop && scale_ == 0.0 && stopped_at_ < 0) stopped_at_ = s.t;

  // q_d = A sin(phi), phi' = w s: q_d' = A w s cos(phi), q_d'' = -A w^2 s^2 sin(phi) + A w s' cos.
  const double A = p_.amplitude, w = p_.frequency;
  const double sp = std::sin(phase_), cp = std::cos(phase_);
  for (int i = 0; i < n_; ++i) {
    ref_.q[i] = A * sp;
    ref_.dq[i] = A * w * scale_ * cp;
    ref_.ddq[i] = -A * w * w * scale_ * scale_ * sp + A * w * dscale * cp;
  }
  phase_ += w * scale_ * p_.dt;

  Vec ff = ref_.ddq;
  for (int i = 0; i < n_; ++i) {
    if (acc_.joint[i] != JointAction::kTrack) ff[i] = 0.0;
  }
  Mat M;
  model_.mass_matrix(s.q, M);
  out_.tau.noalias() = M * ff;
  for (int i = 0; i < n_; ++i) {
    const JointAction a = acc_.joint[i];
    out_.brake[i] = a == JointAction::kBrake || a == JointAction::kCutBrake;
    out_.power_off[i] = a == JointAction::kCutBrake;
    if (a == JointAction::kProbe) {
      out_.tau[i] = std::clamp(acc_.probe_torque[i], -p_.torque_limit[i], p_.torque_limit[i]);
      continue;
    }
    if (a != JointAction::kTrack) {
      out_.tau[i] = 0.0;
      continue;
    }
    const double u = out_.tau[i] + p_.kp[i] * (ref_.q[i] - s.q[i]) + p_.kd[i] * (ref_.dq[i] - s.dq[i]);
    out_.tau[i] = std::clamp(u, -p_.torque_limit[i], p_.torque_limit[i]);
  }
  out_.k = s.k;
  out_.time_scale = scale_;
  out_.mode = acc_.stop ? (scale_ == 0.0 ? ControlMode::kHolding : ControlMode::kStopping)
              : scale_ < 1.0 ? ControlMode::kDerated
                             : ControlMode::kTracking;
  return out_;
}

}  // namespace rfdi
