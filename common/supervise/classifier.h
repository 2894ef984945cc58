// Names the fault class of each detected joint from its signature (DESIGN.md section 2).
//
// Per joint, from the estimated delivered torque tau^_act = tau - zeta^_tau over a window that
// starts settle_s after the joint's detection, each class is a model of tau^_act:
//   free-swinging  tau^_act = 0                      no parameter
//   ramp           tau^_act = gamma (t - T)          least squares line; its slope must stand
//                                                    ramp_min_t_stat standard errors from 0 and
//                                                    rise by abs_tolerance over the window
//   saturated      tau^_act = clamp(tau, +-tau_max)  exact 1-D least squares in tau_max; needs
//                                                    tau_max > abs_tolerance and |tau| above it
//                                                    for saturation_min_fraction of the window
//   locked         the encoder travels less than locked_max_travel from the detection on, the
//                  speed stays under locked_max_speed, while tau varies
// The three torque models compete by BIC (penalty bic_penalty per parameter) over an effective
// sample size that discounts the residuals' autocorrelation; the confidence is the posterior
// probability of the winner against the runner-up. If even the winner leaves a residual RMS over
// max(abs_tolerance, rel_tolerance RMS(tau)) the class is unknown.
//
// Why statistics and not a fixed tolerance: a faulty joint usually stalls on Coulomb friction,
// and with the seed's sgn friction model and a velocity estimate that hovers around zero the
// signature then carries ~1 N*m of noise on the WAM; only long windows resolve a 0.05 N*m/s ramp.
//
// Samples are kept every `decimation` steps in a preallocated ring; evaluate() allocates nothing.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "common/util/types.h"

namespace rfdi {

enum class FaultClass : uint8_t { kNone, kFreeSwinging, kLocked, kRamp, kSaturated, kUnknown };
[[nodiscard]] std::string_view fault_class_name(FaultClass c);

struct ClassifierParams {
  double dt = 0.001;
  double settle_s = 0.25;
  double min_window_s = 0.25;
  double max_window_s = 30.0;
  int decimation = 10;
  double abs_tolerance = 0.1;
  double rel_tolerance = 0.1;
  double ramp_min_t_stat = 6.0;
  double saturation_min_fraction = 0.1;
  double locked_max_speed = 0.01;
  double locked_min_tau_std = 0.1;
  double locked_max_travel = 5e-4;  // rad
  double locked_min_window_s = 0.7;
  double bic_penalty = 3.0;
};

// The outcome of one evaluation of one joint.
struct ClassFit {
  FaultClass cls = FaultClass::kNone;  // kNone: not enough data yet
  double confidence = 0.0;             // 0..1
  double slope = 0.0;                  // ramp: gamma^, N*m/s
  double ramp_start = 0.0;             // ramp: T^, s
  double tau_max = 0.0;                // saturated: tau^_max, N*m
  // Evidence, for logs and tests.
  double tolerance = 0.0, rms_free = 0.0, rms_ramp = 0.0, rms_saturated = 0.0, t_stat = 0.0;
  double window_s = 0.0;
  double n_eff = 0.0, bic_free = 0.0, bic_ramp = 0.0, bic_saturated = 0.0, travel = 0.0;
};

class Classifier {
 public:
  Classifier(int dof, ClassifierParams params);

  // Joint i (0-based) was detected at step k: its window starts settle_s later.
  void on_detection(int joint, int64_t k, double q);
  // Sample k: tau over [k-1, k], the signature zeta^_tau at k, the measured velocity.
  void add(int64_t k, const Vec& tau, const Vec& zeta_tau, const Vec& q, const Vec& dq);
  // Tests every class on joint i's window. No allocation.
  [[nodiscard]] ClassFit evaluate(int joint);
  [[nodiscard]] bool armed(int joint) const { return start_k_[joint] >= 0; }

 private:
  struct Ring {
    std::vector<double> t, tau, act, dq, q;
    int head = 0, size = 0;
  };
  ClassifierParams p_;
  int n_, capacity_;
  std::vector<Ring> ring_;
  std::vector<int64_t> start_k_;
  std::vector<double> q_at_detection_;
  std::vector<int> order_;  // workspace for the saturation fit
  std::vector<double> abs_tau_;
};

}  // namespace rfdi
