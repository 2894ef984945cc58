#include "common/model/robot_model.h"

#include <cmath>

namespace rfdi {

void RobotModel::friction(const Vec& dq, Vec& f) const {
  f.resize(dq.size());
  for (Eigen::Index i = 0; i < dq.size(); ++i) {
    const double c = coulomb_model_ == CoulombModel::kSign ? sgn(dq[i])
                                                           : std::tanh(dq[i] / smoothing_speed_);
    f[i] = fd_[i] * dq[i] + fs_[i] * c;
  }
}

void RobotModel::nonlinear_effects(const Vec& q, const Vec& dq, Vec& N) const {
  Mat C;
  Vec f, g;
  coriolis_matrix(q, dq, C);
  friction(dq, f);
  gravity(q, g);
  N.noalias() = C * dq;
  N += f + g;
}

void RobotModel::set_coulomb_model(CoulombModel m, double smoothing_speed) {
  coulomb_model_ = m;
  smoothing_speed_ = smoothing_speed;
}

Wam2Model::Wam2Model(const Wam2Params& p) : p_(p) {
  fd_.resize(2);
  fs_.resize(2);
  fd_ << p.fd[0], p.fd[1];
  fs_ << p.fs[0], p.fs[1];
}

// Eq. (26): M11 = p1 + 2 p2 cos q2, M12 = M21 = p3 + p2 cos q2, M22 = p3.
void Wam2Model::mass_matrix(const Vec& q, Mat& M) const {
  const double c2 = std::cos(q[1]);
  M.resize(2, 2);
  M(0, 0) = p_.p1 + 2.0 * p_.p2 * c2;
  M(0, 1) = M(1, 0) = p_.p3 + p_.p2 * c2;
  M(1, 1) = p_.p3;
}

// Eq. (26): V_m11 = -p2 s2 q2', V_m12 = -p2 s2 (q1' + q2'), V_m21 = p2 s2 q1', V_m22 = 0.
void Wam2Model::coriolis_matrix(const Vec& q, const Vec& dq, Mat& C) const {
  const double s2 = p_.p2 * std::sin(q[1]);
  C.resize(2, 2);
  C(0, 0) = -s2 * dq[1];
  C(0, 1) = -s2 * (dq[0] + dq[1]);
  C(1, 0) = s2 * dq[0];
  C(1, 1) = 0.0;
}

void Wam2Model::mass_matrix_dot(const Vec& q, const Vec& dq, Mat& dM) const {
  const double s2 = p_.p2 * std::sin(q[1]) * dq[1];
  dM.resize(2, 2);
  dM(0, 0) = -2.0 * s2;
  dM(0, 1) = dM(1, 0) = -s2;
  dM(1, 1) = 0.0;
}

void Wam2Model::gravity(const Vec& q, Vec& g) const { g = Vec::Zero(q.size()); }

std::unique_ptr<RobotModel> Wam2Model::clone() const {
  auto m = std::make_unique<Wam2Model>(p_);
  m->set_coulomb_model(coulomb_model_, smoothing_speed_);
  return m;
}

}  // namespace rfdi
