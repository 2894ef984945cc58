// Fault identification: estimates of the fault signature from q, q' and tau, no acceleration.
//
// SeedObserver: the nonlinear observer of the seed, eqs. (8)-(14), started at T_f:
//   q^'(T_f) = q'(T_f)                                         (eq. 9)
//   q^'' = tau_bar - N_bar - zeta^, tau_bar = M^-1 tau, N_bar = M^-1 N      (eqs. 9, 11, 2, 4)
//   e = q^' - q'                                                (eq. 8)
//   zeta^ = int (K0 + I) e + int K1 sgn(e) + (K0 + I)(e(t) - e(T_f))    (eq. 14)
// zeta^ estimates zeta_bar = M^-1 zeta (eq. 3), which mixes the joints; zeta^_tau = M(q) zeta^
// estimates zeta in N*m and isolates them. Integrals by explicit Euler at the sample rate.
//
// MomentumObserver (De Luca and Mattone, the seed's ref. [1]): with p = M q' and
// p' = tau - zeta + C^T q' - F(q') - g, the estimate z of zeta obeys z' = K_I (zeta - z):
//   z = K_I ( int (tau + C^T q' - F - g - z) - (p - p(T_f)) ).
// It is first order, so it lags a time-varying fault by about 1/K_I.
//
// Both take each sample's tau_applied as the torque over [k-1, k]. step() allocates nothing.
#pragma once

#include <cmath>
#include <memory>
#include <string_view>

#include "common/fdi/detector.h"
#include "common/model/robot_model.h"
#include "common/util/samples.h"

namespace rfdi {

enum class IdentifierMethod { kSeedObserver, kMomentumObserver };
[[nodiscard]] std::string_view identifier_method_name(IdentifierMethod m);

// No defaults: unset (NaN, empty) until the configuration sets it (rfdi::default_params()).
struct IdentifierParams {
  double dt = NAN;
  IdentifierMethod method = IdentifierMethod::kSeedObserver;
  Vec k0, k1;          // seed eq. (30) [per joint]
  Vec momentum_gain;   // K_I [per joint], 1/s
};

// rfdi/identifier/signature.
struct Signature {
  int64_t k = 0;
  bool active = false;  // false until started
  Vec zeta_hat;         // estimate of zeta_bar = M^-1 zeta, rad/s^2
  Vec zeta_tau;         // estimate of zeta, N*m
  Vec e;                // velocity observer error (seed observer), rad/s
};

class Identifier {
 public:
  virtual ~Identifier() = default;
  // Starts the observer at this sample (T_f); a no-op once started.
  virtual void start(const JointSample& s) = 0;
  // Feeds sample k; returns the signature (inactive before start). No allocation.
  virtual const Signature& step(const JointSample& s) = 0;
  [[nodiscard]] virtual bool started() const = 0;
  [[nodiscard]] virtual IdentifierMethod method() const = 0;
};

// Throws std::invalid_argument on bad parameters.
[[nodiscard]] std::unique_ptr<Identifier> make_identifier(const RobotModel& model,
                                                          const IdentifierParams& p);

// When the observer runs, one rule for rfdi sim and the identifier service: from the first sample
// if `always_on`, else from the first detection on any joint (T_f, the seed's start). A gap in the
// step numbers (a stalled or restarted service upstream) starts it again from the sample after
// the gap, if it had started: its integration holds for one step only.
class IdentifierStage {
 public:
  IdentifierStage(const RobotModel& model, IdentifierParams params, bool always_on);
  // Sample s with the detector's result of the same step.
  const Signature& step(const JointSample& s, const DetectorResult& det);
  [[nodiscard]] const Identifier& identifier() const { return *id_; }
  // True on the step the observer (re)started.
  [[nodiscard]] bool started_now() const { return started_now_; }
  [[nodiscard]] int64_t gaps() const { return gaps_; }

 private:
  const RobotModel& model_;
  IdentifierParams p_;
  bool always_on_;
  std::unique_ptr<Identifier> id_;
  int64_t last_k_ = -1, gaps_ = 0;
  bool started_now_ = false;
};

}  // namespace rfdi
