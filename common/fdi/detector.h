// Fault detection by the prediction-error residual of the seed's reference [3], with the seed's
// dead-zone thresholds (eq. 28) and filter parameters (eq. 29). README "How it works":
//
//   eps = F[tau - M(q) q'' - N(q, q')],   F(s) = alpha / (s + beta),
//
// computed without acceleration through the momentum p = M q' (M q'' = p' - M' q'):
//
//   x' = -beta x + alpha (tau - N + M' q' + beta M q'),   eps = x - alpha M q',
//   x(0) = alpha M(q0) q0'.
//
// With an exact model eps = F[zeta]: each joint's residual sees only its own fault.
// Discretization: the torque is held over each step (exact zero-order hold); the smooth part of
// the input is interpolated linearly between samples (exact first-order hold), so the only
// discretization error is that of the linear interpolation, O(dt^2).
//
// Dead zone, eq. (28): D[eps_i] = |eps_i| if |eps_i| > mu_i, else 0. A joint is detected when
// D[eps_i] > 0 for `persistence` consecutive samples (more just after another joint's detection:
// see DetectorParams' isolation); the detection is latched. A braked joint is not detected (the
// brake's torque is not in the model), nor for five filter time constants after its release.
// A gap in the step numbers restarts the filter from that sample.
//
// step() allocates nothing.
#pragma once

#include <cmath>

#include "common/model/robot_model.h"
#include "common/util/samples.h"

namespace rfdi {

// No defaults: unset (NaN, -1, empty) until the configuration sets it (rfdi::default_params()).
struct DetectorParams {
  double dt = NAN;
  double alpha = NAN;
  double beta = NAN;
  Vec mu;              // N*m [per joint]
  int persistence = -1;
  // Isolation: a joint that crosses its threshold within isolation_window_steps after another
  // joint's detection is detected only once it has stayed above for isolation_persistence
  // samples of one sign. A joint that stops dead (a lock) makes the others' velocities jump, which
  // the filtered velocity estimate follows late, so their residuals ring for the filter's
  // settling time, each lobe shorter than that; a fault of their own keeps them above. 0: off.
  int isolation_window_steps = -1;
  int isolation_persistence = -1;
};

struct DetectorResult {
  int64_t k = 0;
  Vec eps;             // residual, N*m
  Vec dead_zone;       // D[eps], N*m
  JointMask detected{};      // latched
  JointMask new_detection{};  // detected at this step
};

class Detector {
 public:
  Detector(const RobotModel& model, DetectorParams params);

  // Feeds sample k (its tau_applied is the torque over [k-1, k]). The first sample initializes.
  const DetectorResult& step(const JointSample& s);
  [[nodiscard]] const DetectorResult& result() const { return r_; }
  [[nodiscard]] const DetectorParams& params() const { return p_; }
  // Gaps in the samples so far (each restarted the filter).
  [[nodiscard]] int64_t gaps() const { return gaps_; }
  // Whether joint i's detection was suspended at the last sample (braked, or its filter still
  // forgetting the brake): its residual there says nothing about a fault (rfdi calibrate leaves
  // such samples out).
  [[nodiscard]] bool suspended(int i) const { return started_ && r_.k <= quiet_until_[i]; }

 private:
  void smooth_input(const JointSample& s, const Mat& M, Vec& out) const;

  const RobotModel& model_;
  DetectorParams p_;
  int n_;
  bool started_ = false;
  double a_, g0_, c0_, c1_;
  Vec x_, s_prev_;
  std::array<int, kMaxJoints> above_{}, above_sign_{};
  int64_t last_detection_k_ = -1;
  int64_t last_k_ = -1;
  int64_t gaps_ = 0;
  int64_t quiet_steps_ = 0;
  std::array<int64_t, kMaxJoints> quiet_until_{};
  DetectorResult r_;
};

}  // namespace rfdi
