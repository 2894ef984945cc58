#include "common/fdi/detector.h"

#include <cmath>
#include <stdexcept>

namespace rfdi {

Detector::Detector(const RobotModel& model, DetectorParams params)
    : model_(model), p_(std::move(params)), n_(model.dof()) {
  if (p_.mu.size() != n_) throw std::invalid_argument("detector: mu needs one value per joint");
  if (p_.beta <= 0 || p_.dt <= 0) throw std::invalid_argument("detector: beta and dt must be > 0");
  const double h = p_.dt, b = p_.beta;
  a_ = std::exp(-b * h);
  g0_ = (1.0 - a_) / b;                                  // int_0^h e^{-b(h-s)} ds
  c1_ = g0_ - (1.0 - a_ * (1.0 + b * h)) / (b * b * h);  // int_0^h e^{-b(h-s)} s/h ds
  c0_ = g0_ - c1_;
  r_.eps = r_.dead_zone = x_ = s_prev_ = Vec::Zero(n_);
  quiet_steps_ = static_cast<int64_t>(std::ceil(5.0 / (b * h)));
  quiet_until_.fill(-1);
}

// The smooth part of the filter input: -N + M' q' + beta M q'.
void Detector::smooth_input(const JointSample& s, const Mat& M, Vec& out) const {
  Mat dM;
  Vec N;
  model_.mass_matrix_dot(s.q, s.dq, dM);
  model_.nonlinear_effects(s.q, s.dq, N);
  out.noalias() = dM * s.dq;
  out.noalias() += p_.beta * M * s.dq;
  out -= N;
}

const DetectorResult& Detector::step(const JointSample& s) {
  Mat M;
  model_.mass_matrix(s.q, M);
  Vec sk;
  smooth_input(s, M, sk);
  // A gap in the samples (a service that stalled or joined late): the filter's discretization
  // holds for one step only, so it starts again from this sample, as at the first one; the
  // latched detections stay.
  const bool gap = started_ && s.k != last_k_ + 1;
  if (gap) {
    ++gaps_;
    above_.fill(0);
  }
  if (!started_ || gap) {
    x_.noalias() = p_.alpha * M * s.dq;  // x(0) = alpha M(q0) q0'
    started_ = true;
  } else {
    x_ = a_ * x_ + p_.alpha * (g0_ * s.tau_applied + c0_ * s_prev_ + c1_ * sk);
  }
  s_prev_ = sk;
  r_.eps = x_;
  r_.eps.noalias() -= p_.alpha * M * s.dq;
  r_.k = s.k;
  last_k_ = s.k;
  const bool after_other = last_detection_k_ >= 0 && s.k - last_detection_k_ <= p_.isolation_window_steps;
  const int needed = after_other ? std::max(p_.persistence, p_.isolation_persistence) : p_.persistence;
  bool any = false;
  for (int i = 0; i < n_; ++i) {
    const double e = std::abs(r_.eps[i]);
    r_.dead_zone[i] = e > p_.mu[i] ? e : 0.0;  // eq. (28)
    // Consecutive samples above the threshold, of one sign (a velocity-lag transient rings).
    const int sign = r_.eps[i] > 0 ? 1 : -1;
    above_[i] = r_.dead_zone[i] > 0.0 ? (sign == above_sign_[i] ? above_[i] + 1 : 1) : 0;
    above_sign_[i] = sign;
    // A braked joint: the brake's torque is not in the model, so the residual cannot tell a
    // fault there; nor while the filter forgets it after the release (five time constants).
    if (s.braked[i]) quiet_until_[i] = s.k + quiet_steps_;
    if (s.k <= quiet_until_[i]) above_[i] = 0;
    r_.new_detection[i] = !r_.detected[i] && above_[i] >= needed;
    if (r_.new_detection[i]) r_.detected[i] = any = true;
  }
  if (any) last_detection_k_ = s.k;
  return r_;
}

}  // namespace rfdi
