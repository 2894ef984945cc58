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
  // M(q) and N(q, q') of a two-joint model at once, in fixed size: the plant's hot path (one
  // sin/cos pair for both, no run-time sizes). False, with nothing written, for a model that has
  // no such form; the plant then takes the general path.
  virtual bool dynamics2(const Eigen::Vector2d& q, const Eigen::Vector2d& dq, Eigen::Matrix2d& M,
                         Eigen::Vector2d& N) const {
    (void)q, (void)dq, (void)M, (void)N;
    return false;
  }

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
  bool dynamics2(const Eigen::Vector2d& q, const Eigen::Vector2d& dq, Eigen::Matrix2d& M,
                 Eigen::Vector2d& N) const override;
  [[nodiscard]] std::unique_ptr<RobotModel> clone() const override;

  [[nodiscard]] const Wam2Params& params() const { return p_; }

 private:
  Wam2Params p_;
};

}  // namespace rfdi
