// Rigid-body model of an n-joint manipulator (README "How it works"):
//
//   M(q) q'' + C(q, q') q' + F_d q' + F_s sgn(q') + g(q) = tau - zeta
//
// and N(q, q') = C q' + F_d q' + F_s sgn(q') + g, everything but the inertia term (seed eq. 1-2).
// The built-in robot is the seed's two-link planar Barrett WAM, eq. (26), where C is the seed's V_m.
//
// All functions are const, allocate nothing, and may be called every step from any thread.
// Dimensions: q, dq are n-vectors; matrices n x n; torques N*m.
#pragma once

#include <cmath>
#include <memory>
#include <string>

#include "common/util/types.h"

namespace rfdi {

// How the model writes Coulomb friction.
enum class CoulombModel {
  kSign,    // F_s sgn(q'): the seed's model, used by every estimator
  kSmooth,  // F_s tanh(q'/v_s): a real joint, used by the simulated plant
};

class RobotModel {
 public:
  virtual ~RobotModel() = default;

  [[nodiscard]] virtual int dof() const = 0;
  [[nodiscard]] virtual std::string name() const = 0;

  // Inertia matrix M(q), symmetric positive definite.
  virtual void mass_matrix(const Vec& q, Mat& M) const = 0;
  // Centripetal-Coriolis matrix C(q, q') with M' - 2C skew-symmetric.
  virtual void coriolis_matrix(const Vec& q, const Vec& dq, Mat& C) const = 0;
  // Time derivative M'(q, q') of the inertia matrix along the motion.
  virtual void mass_matrix_dot(const Vec& q, const Vec& dq, Mat& dM) const = 0;
  // Gravity torque g(q).
  virtual void gravity(const Vec& q, Vec& g) const = 0;

  // Friction F_d q' + F_s sgn(q') (or its smooth form).
  void friction(const Vec& dq, Vec& f) const;
  // N(q, q') = C q' + friction + g.
  void nonlinear_effects(const Vec& q, const Vec& dq, Vec& N) const;
  [[nodiscard]] const Vec& viscous() const { return fd_; }
  [[nodiscard]] const Vec& coulomb() const { return fs_; }
  void set_coulomb_model(CoulombModel m, double smoothing_speed);

  // A copy with its own parameters (the plant's true robot may differ from the model).
  [[nodiscard]] virtual std::unique_ptr<RobotModel> clone() const = 0;

 protected:
  Vec fd_;
  Vec fs_;
  CoulombModel coulomb_model_ = CoulombModel::kSign;
  double smoothing_speed_ = 0.002;
};

// Parameters of the seed's eq. (26). No defaults: NaN until the configuration sets them
// (robot in deploy/config/defaults.pbtxt; rfdi::default_params().model).
struct Wam2Params {
  double p1 = NAN;  // kg*m^2
  double p2 = NAN;  // kg*m^2
  double p3 = NAN;  // kg*m^2
  double fd[2] = {NAN, NAN};  // N*m*s
  double fs[2] = {NAN, NAN};  // N*m
};

// The two-link planar WAM of the seed, eq. (26). No gravity in the plane of motion.
class Wam2Model final : public RobotModel {
 public:
  explicit Wam2Model(const Wam2Params& p);

  [[nodiscard]] int dof() const override { return 2; }
  [[nodiscard]] std::string name() const override { return "wam2"; }
  void mass_matrix(const Vec& q, Mat& M) const override;
  void coriolis_matrix(const Vec& q, const Vec& dq, Mat& C) const override;
  void mass_matrix_dot(const Vec& q, const Vec& dq, Mat& dM) const override;
  void gravity(const Vec& q, Vec& g) const override;
  // M(q) and N(q, q') at once, in fixed size, from cos q2 and sin q2 given: the plant's hot
  // path (Plant::integrate2 carries them from stage to stage instead of calling sincos at every
  // evaluation). Inline, not virtual.
  void dynamics2_trig(double c2, double sin_q2, const Eigen::Vector2d& dq, Eigen::Matrix2d& M,
                      Eigen::Vector2d& N) const;
  [[nodiscard]] std::unique_ptr<RobotModel> clone() const override;

  [[nodiscard]] const Wam2Params& params() const { return p_; }

 private:
  Wam2Params p_;
};

// tanh(x) from one exp(): (1 - e^-2|x|) / (1 + e^-2|x|), within 2.3e-16 of std::tanh in absolute
// terms (what the friction torque f_s tanh needs; relatively it is coarser below |x| ~ 1e-3) at
// a fraction of its cost: std::tanh was a third of the plant's step.
inline double tanh_abs_accurate(double x) {
  // Beyond 19.1 the quotient rounds to 1 (and exp(-2|x|) would take libm's slow underflow path).
  if (std::abs(x) > 20.0) return std::copysign(1.0, x);
  const double e = std::exp(-2.0 * std::abs(x));
  return std::copysign((1.0 - e) / (1.0 + e), x);
}

// Eq. (26) again, M and N = V_m q' + friction together (no gravity): the same terms as
// mass_matrix(), coriolis_matrix() and friction(), in the same order of operations.
inline void Wam2Model::dynamics2_trig(double c2, double sin_q2, const Eigen::Vector2d& dq,
                                      Eigen::Matrix2d& M, Eigen::Vector2d& N) const {
  const double s2 = p_.p2 * sin_q2;
  M(0, 0) = p_.p1 + 2.0 * p_.p2 * c2;
  M(0, 1) = M(1, 0) = p_.p3 + p_.p2 * c2;
  M(1, 1) = p_.p3;
  N[0] = (-s2 * dq[1]) * dq[0] + (-s2 * (dq[0] + dq[1])) * dq[1];
  N[1] = (s2 * dq[0]) * dq[0] + 0.0 * dq[1];
  for (int i = 0; i < 2; ++i) {
    const double c = coulomb_model_ == CoulombModel::kSign
                         ? sgn(dq[i])
                         : tanh_abs_accurate(dq[i] / smoothing_speed_);
    N[i] += fd_[i] * dq[i] + fs_[i] * c;
  }
}

}  // namespace rfdi
