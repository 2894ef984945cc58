// The model against its own physics: M symmetric positive definite, M' - 2C skew-symmetric, and
// C q' equal to the Euler-Lagrange equations of L = 1/2 q'^T M(q) q' by finite differences.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "common/config/config.h"
#include "common/model/robot_model.h"

namespace rfdi {
namespace {

class ModelTest : public ::testing::Test {
 protected:
  Wam2Model model_{default_params().model};
  std::mt19937 rng_{7};
  Vec random_vec(double scale) {
    std::uniform_real_distribution<double> u(-scale, scale);
    Vec v(2);
    v << u(rng_), u(rng_);
    return v;
  }
};

TEST_F(ModelTest, MassMatrixIsSymmetricPositiveDefinite) {
  for (int trial = 0; trial < 200; ++trial) {
    Mat M;
    model_.mass_matrix(random_vec(M_PI), M);
    EXPECT_DOUBLE_EQ(M(0, 1), M(1, 0));
    const Eigen::Matrix2d M2 = M;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(M2);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
  }
}

TEST_F(ModelTest, MassMatrixMatchesEquation26) {
  Vec q(2);
  q << 0.3, 0.7;
  Mat M;
  model_.mass_matrix(q, M);
  EXPECT_NEAR(M(0, 0), 1.35 + 2 * 0.0529 * std::cos(0.7), 1e-15);
  EXPECT_NEAR(M(0, 1), 0.2502 + 0.0529 * std::cos(0.7), 1e-15);
  EXPECT_NEAR(M(1, 1), 0.2502, 1e-15);
}

TEST_F(ModelTest, MassMatrixDotMinusTwoCIsSkewSymmetric) {
  for (int trial = 0; trial < 200; ++trial) {
    const Vec q = random_vec(M_PI), dq = random_vec(3.0);
    Mat dM, C;
    model_.mass_matrix_dot(q, dq, dM);
    model_.coriolis_matrix(q, dq, C);
    const Mat S = dM - 2.0 * C;
    EXPECT_NEAR((S + S.transpose()).norm(), 0.0, 1e-14);
  }
}

TEST_F(ModelTest, MassMatrixDotMatchesFiniteDifference) {
  const double h = 1e-6;
  for (int trial = 0; trial < 50; ++trial) {
    const Vec q = random_vec(M_PI), dq = random_vec(3.0);
    Mat dM, Mp, Mm;
    model_.mass_matrix_dot(q, dq, dM);
    model_.mass_matrix(q + h * dq, Mp);
    model_.mass_matrix(q - h * dq, Mm);
    EXPECT_NEAR((dM - (Mp - Mm) / (2 * h)).norm(), 0.0, 1e-8);
  }
}

// d/dt(dL/dq') - dL/dq = M q'' + [M' q' - 1/2 d(q'^T M q')/dq]; the bracket must equal C q'.
TEST_F(ModelTest, CoriolisMatchesLagrangianFiniteDifference) {
  const double h = 1e-6;
  for (int trial = 0; trial < 50; ++trial) {
    const Vec q = random_vec(M_PI), dq = random_vec(3.0);
    Mat Mp, Mm, C;
    model_.mass_matrix(q + h * dq, Mp);
    model_.mass_matrix(q - h * dq, Mm);
    Vec expected = (Mp - Mm) / (2 * h) * dq;
    for (int j = 0; j < 2; ++j) {
      Vec e = Vec::Zero(2);
      e[j] = h;
      model_.mass_matrix(q + e, Mp);
      model_.mass_matrix(q - e, Mm);
      const double dT = 0.5 * dq.dot((Mp - Mm) * dq) / (2 * h);
      expected[j] -= dT;
    }
    model_.coriolis_matrix(q, dq, C);
    EXPECT_NEAR((C * dq - expected).norm(), 0.0, 1e-7);
  }
}

TEST_F(ModelTest, NonlinearEffectsAddFrictionToCoriolis) {
  const Vec q = random_vec(1.0);
  Vec dq(2);
  dq << 0.5, -0.2;
  Vec N;
  Mat C;
  model_.nonlinear_effects(q, dq, N);
  model_.coriolis_matrix(q, dq, C);
  const Vec cq = C * dq;
  EXPECT_NEAR(N[0], cq[0] + 0.8838 * 0.5 + 1.50246, 1e-12);
  EXPECT_NEAR(N[1], cq[1] - 0.66285 * 0.2 - 0.7074, 1e-12);
}

}  // namespace
}  // namespace rfdi
