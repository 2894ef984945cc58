// The supervisor's commitment rule and staged responses on synthetic signatures whose class is
// known by construction: a free-swinging joint 1 (its actuator delivers nothing) on the WAM.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/config/config.h"
#include "common/sim/simulation.h"

namespace rfdi {
namespace {

struct History {
  std::vector<Diagnosis> diagnoses;
  std::vector<Alert> alerts;
  std::vector<Response> responses;
};

// Detected at 1 s; tau a sinusoid; the signature says the actuator delivers act(t) + noise.
template <typename Act>
History drive(Act act, bool applied, double seconds = 12.0) {
  SystemParams p = ConfigBuilder().build();
  p.supervisor.apply_responses = applied;
  const auto model = make_estimator_model(p);
  Supervisor sup(*model, p.supervisor);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.3);
  JointSample s;
  s.q = s.dq = s.tau_applied = Vec::Zero(2);
  DetectorResult det;
  det.eps = det.dead_zone = Vec::Zero(2);
  Signature sig;
  sig.active = true;
  sig.zeta_hat = sig.zeta_tau = sig.e = Vec::Zero(2);
  for (int64_t k = 0; k < static_cast<int64_t>(seconds * 1000); ++k) {
    const double t = k * 1e-3;
    s.k = k;
    s.t = t;
    s.q << 0.8 * std::sin(t), 0.8 * std::sin(t);
    s.dq << 0.8 * std::cos(t), 0.8 * std::cos(t);
    s.tau_applied << 5 * std::sin(t), 2 * std::sin(t);
    det.new_detection.fill(false);
    det.new_detection[0] = k == 1000;
    det.dead_zone[0] = k == 1000 ? 0.04 : 0.0;
    sig.k = k;
    sig.zeta_tau[0] = k >= 1000 ? s.tau_applied[0] - act(t) - noise(rng) : 0.0;
    sig.zeta_tau[1] = 0.0;
    sup.step(s, det, sig);
  }
  return {sup.diagnoses(), sup.alerts(), sup.responses()};
}

TEST(Supervisor, UndeterminedUntilTheClassHoldsThenCommittedOnce) {
  const History r = drive([](double) { return 0.0; }, false);
  ASSERT_FALSE(r.diagnoses.empty());
  // The first diagnosis comes 80 ms after the detection and is undetermined: a ramp that has
  // just begun looks the same.
  const Diagnosis& first = r.diagnoses.front();
  EXPECT_EQ(first.cls, FaultClass::kUndetermined);
  EXPECT_FALSE(first.committed());
  EXPECT_NEAR(first.t, 1.08, 1e-9);
  EXPECT_GE(first.fit.candidates[static_cast<int>(FaultClass::kFreeSwinging)], 0.03);
  EXPECT_GE(first.fit.candidates[static_cast<int>(FaultClass::kRamp)], 0.03);
  // Committed once, to free-swinging, with the probability the rule asks.
  int commits = 0;
  for (const Diagnosis& d : r.diagnoses) {
    double sum = 0;
    for (double x : d.fit.candidates) sum += x;
    EXPECT_NEAR(sum, 1.0, 1e-9);
    if (!d.committed()) continue;
    ++commits;
    EXPECT_EQ(d.cls, FaultClass::kFreeSwinging);
    EXPECT_GE(d.fit.confidence, 0.95);
  }
  EXPECT_EQ(commits, 1);
  // Alerts: the detection, the provisional response, the commitment; no undetermined update.
  ASSERT_EQ(r.alerts.size(), 3u);
  EXPECT_EQ(r.alerts[0].cls, FaultClass::kNone);
  EXPECT_EQ(r.alerts[1].cls, FaultClass::kUndetermined);
  EXPECT_EQ(r.alerts[1].response, Action::kBrakeHold);
  EXPECT_EQ(r.alerts[2].cls, FaultClass::kFreeSwinging);
  EXPECT_FALSE(r.alerts[1].applied);  // advisory: recommended
  ASSERT_EQ(r.responses.size(), 2u);
  EXPECT_TRUE(r.responses[0].provisional);
  EXPECT_FALSE(r.responses[1].provisional);
}

TEST(Supervisor, ARampIsCommittedAsRampNotFirstAsFreeSwinging) {
  const History r = drive([](double t) { return 0.3 * (t - 1.0); }, false);
  FaultClass first_committed = FaultClass::kNone;
  for (const Diagnosis& d : r.diagnoses) {
    if (d.committed()) {
      first_committed = d.cls;
      break;
    }
  }
  EXPECT_EQ(first_committed, FaultClass::kRamp);
}

TEST(Supervisor, AppliedTheProvisionalBrakeIsInForceWithin100ms) {
  const History r = drive([](double) { return 0.0; }, true, 3.0);
  ASSERT_FALSE(r.responses.empty());
  const Response& x = r.responses.front();
  EXPECT_TRUE(x.provisional);
  EXPECT_TRUE(x.applied);
  EXPECT_EQ(x.action, Action::kBrakeHold);
  EXPECT_LE(x.apply_step - 1000, 100);
}

// A saturation whose clamp shows at once is no candidate for the brake: no provisional response,
// the derate once committed.
TEST(Supervisor, ASaturationIsNotBrakedOnAGuess) {
  const History r = drive([](double t) { return std::clamp(5 * std::sin(t), -2.0, 2.0); }, true, 8.0);
  ASSERT_FALSE(r.responses.empty());
  EXPECT_FALSE(r.responses.front().provisional);
  EXPECT_EQ(r.responses.front().action, Action::kDerate);
}

}  // namespace
}  // namespace rfdi
