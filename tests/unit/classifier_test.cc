// The classifier on synthetic signatures whose class is known by construction.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/supervise/classifier.h"

namespace rfdi {
namespace {

// Feeds 10 s of samples: tau a sinusoid of amplitude `amp`, the signature such that
// tau - zeta_tau = act(t, tau) + noise, the joint moving.
template <typename Act>
ClassFit classify(Act act, double amp = 3.0, double noise = 0.05) {
  ClassifierParams p;
  Classifier c(1, p);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, noise);
  c.on_detection(0, 0, 0.0, 0.0);
  Vec tau(1), z(1), q(1), dq(1);
  for (int64_t k = 0; k < 10000; ++k) {
    const double t = k * 1e-3;
    tau[0] = amp * std::sin(2 * t);
    z[0] = tau[0] - act(t, tau[0]) - n(rng);
    q[0] = 0.5 * std::sin(t);
    dq[0] = 0.5 * std::cos(t);
    c.add(k, tau, z, q, dq);
  }
  return c.evaluate(0);
}

TEST(Classifier, FreeSwinging) {
  const ClassFit f = classify([](double, double) { return 0.0; });
  EXPECT_EQ(f.cls, FaultClass::kFreeSwinging);
}

TEST(Classifier, RampWithItsSlope) {
  const ClassFit f = classify([](double t, double) { return 0.1 * t; });
  EXPECT_EQ(f.cls, FaultClass::kRamp);
  EXPECT_NEAR(f.slope, 0.1, 0.01);
}

TEST(Classifier, SaturatedWithItsLimit) {
  const ClassFit f = classify([](double, double tau) { return std::clamp(tau, -1.2, 1.2); });
  EXPECT_EQ(f.cls, FaultClass::kSaturated);
  EXPECT_NEAR(f.tau_max, 1.2, 0.03);
}

TEST(Classifier, UnknownWhenNothingFits) {
  const ClassFit f = classify([](double t, double) { return 2.0 * std::sin(7 * t); });
  EXPECT_EQ(f.cls, FaultClass::kUnknown);
}

}  // namespace
}  // namespace rfdi
