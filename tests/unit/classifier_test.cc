// The classifier on synthetic signatures whose class is known by construction.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <tuple>

#include "common/config/config.h"
#include "common/supervise/classifier.h"

namespace rfdi {
namespace {

// The configured classifier (deploy/config/defaults.pbtxt, its sensor-derived limits included).
ClassifierParams defaults() { return ConfigBuilder().build().supervisor.classifier; }

// Feeds 10 s of samples: tau a sinusoid of amplitude `amp`, the signature such that
// tau - zeta_tau = act(t, tau) + noise, the joint moving.
template <typename Act>
ClassFit classify(Act act, double amp = 3.0, double noise = 0.05, int64_t steps = 10000) {
  const ClassifierParams p = defaults();
  Classifier c(1, p);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, noise);
  c.on_detection(0, 0, 0.0, 0.0);
  Vec tau(1), z(1), q(1), dq(1);
  for (int64_t k = 0; k < steps; ++k) {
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

// The friction correction: a true friction 10 % above the model's puts 0.1 F(q') into the
// signature before the detection and after it; fitted before, it is taken out of the clamp fit.
// With the signature's noise alone before the detection, c stays 0. `excess` is the true
// friction's excess over the model's, as a multiple of the model's F.
ClassFit saturated_with_friction(double excess, double t_stat, double* c_out) {
  ClassifierParams p = defaults();
  p.friction_min_t_stat = t_stat;
  Classifier c(1, p);
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 0.05);
  Vec tau(1), z(1), q(1), dq(1);
  const int64_t detection = 10000, end = 20000;
  for (int64_t k = 0; k < end; ++k) {
    const double t = k * 1e-3;
    tau[0] = 3.0 * std::sin(2 * t);
    q[0] = 0.5 * std::sin(t);
    dq[0] = 0.5 * std::cos(t);
    const double model_f = p.friction_viscous[0] * dq[0] + std::copysign(p.friction_coulomb[0], dq[0]);
    // The observer sees what the model does not: the friction's excess, and after the onset the
    // clamp (the delivered torque clamp(tau, 1.2)).
    const double act = k >= detection ? std::clamp(tau[0], -1.2, 1.2) : tau[0];
    z[0] = tau[0] - act + excess * model_f + n(rng);
    if (k == detection) c.on_detection(0, k, q[0], dq[0]);
    c.add(k, tau, z, q, dq);
  }
  *c_out = c.friction_scale(0);
  return c.evaluate(0);
}

TEST(FrictionCorrection, AFrictionUnlikeTheModelsIsFittedBeforeTheDetectionAndTakenOut) {
  double c = 0;
  const ClassFit on = saturated_with_friction(0.1, defaults().friction_min_t_stat, &c);
  EXPECT_NEAR(c, 0.1, 0.01);
  EXPECT_EQ(on.cls, FaultClass::kSaturated);
  EXPECT_NEAR(on.tau_max, 1.2, 0.012);  // 1 %
  // The same data uncorrected (a t-statistic no fit reaches): the clamp level is biased by the
  // friction's excess, which is why the correction is there.
  const ClassFit off = saturated_with_friction(0.1, 1e9, &c);
  EXPECT_EQ(c, 0.0);
  EXPECT_GT(std::abs(off.tau_max - 1.2), 0.015);
  EXPECT_LT(std::abs(on.tau_max - 1.2), std::abs(off.tau_max - 1.2) / 2);
  // The model's friction true: c is not resolved and stays 0; the fit is the plain one.
  const ClassFit none = saturated_with_friction(0.0, defaults().friction_min_t_stat, &c);
  EXPECT_EQ(c, 0.0);
  EXPECT_NEAR(none.tau_max, 1.2, 0.012);
}

double p(const ClassFit& f, FaultClass c) { return f.candidates[static_cast<int>(c)]; }

TEST(Candidates, SumToOneAndNameTheLeader) {
  for (const ClassFit& f : {classify([](double, double) { return 0.0; }),
                            classify([](double t, double) { return 0.1 * t; }),
                            classify([](double, double tau) { return std::clamp(tau, -1.2, 1.2); })}) {
    double sum = 0;
    for (double x : f.candidates) sum += x;
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_DOUBLE_EQ(f.confidence, p(f, f.cls));
    for (double x : f.candidates) EXPECT_LE(x, f.confidence);
  }
}

// Right after a ramp's onset its torque is still ~0: the window cannot tell it from a
// free-swinging joint, and both stay candidates; over a long window of zero torque the ray's
// slope interval falls below ramp_min_slope and the ramp is excluded.
TEST(Candidates, AnUnresolvedRampStaysPossibleUntilItsSlopeIsExcluded) {
  const auto zero = [](double, double) { return 0.0; };
  const ClassFit early = classify(zero, 3.0, 0.3, 150);  // 0.12 s of window
  EXPECT_GT(p(early, FaultClass::kRamp), 0.3);
  EXPECT_GT(p(early, FaultClass::kFreeSwinging), 0.3);
  const ClassFit late = classify(zero, 3.0, 0.3, 10000);
  EXPECT_EQ(late.cls, FaultClass::kFreeSwinging);
  EXPECT_EQ(p(late, FaultClass::kRamp), 0.0);
  EXPECT_GT(late.confidence, 0.99);
}

TEST(Candidates, ASaturationThatShowsItsClampExcludesFreeSwingingAndRamp) {
  const ClassFit f = classify([](double, double tau) { return std::clamp(tau, -1.2, 1.2); });
  EXPECT_GT(p(f, FaultClass::kSaturated), 0.999);
  EXPECT_LT(p(f, FaultClass::kFreeSwinging), 1e-3);
}

// The tie rule: of equally probable classes the one whose response is the more cautious leads.
TEST(Candidates, ATrueTieGoesToTheMoreCautiousClass) {
  EXPECT_GT(tie_rank(FaultClass::kRamp), tie_rank(FaultClass::kFreeSwinging));
  EXPECT_GT(tie_rank(FaultClass::kFreeSwinging), tie_rank(FaultClass::kUnknown));
  EXPECT_GT(tie_rank(FaultClass::kUnknown), tie_rank(FaultClass::kLocked));
  EXPECT_GT(tie_rank(FaultClass::kLocked), tie_rank(FaultClass::kSaturated));
  // A joint that was at rest when it stopped answering and stays still while it takes torque,
  // too little for a free joint to creep two travel limits in the window (HeldAgainstCreep):
  // a lock holds it, or friction holds a free-swinging joint or a ramp not yet resolved. The
  // three are exactly as likely, and the ramp (cut the actuator, brake, stop) leads.
  ClassifierParams prm = defaults();
  Classifier c(1, prm);
  Vec tau(1), z(1), q(1), dq(1);
  q[0] = 0.3;
  dq[0] = 0.0;
  for (int64_t k = 0; k < 1000; ++k) {  // a window past locked_min_window_s
    tau[0] = 3 * std::sin(0.02 * k);
    z[0] = tau[0] - 1.5 * std::sin(0.013 * k);  // well over the tolerance's noise floor
    if (k == 0) c.on_detection(0, k, q[0], dq[0]);
    c.add(k, tau, z, q, dq);
  }
  const ClassFit f = c.evaluate(0);
  ASSERT_NE(f.cls, FaultClass::kNone);
  EXPECT_LT(f.creep, prm.locked_creep_travels * prm.locked_max_travel[0]);
  EXPECT_GT(p(f, FaultClass::kLocked), 0.0);
  EXPECT_DOUBLE_EQ(p(f, FaultClass::kLocked), p(f, FaultClass::kFreeSwinging));
  EXPECT_DOUBLE_EQ(p(f, FaultClass::kRamp), p(f, FaultClass::kFreeSwinging));
  EXPECT_EQ(f.cls, FaultClass::kRamp);
}

// A joint that was moving and stopped dead is locked after min_window_s; one that was moving
// but goes on moving is not.
TEST(Candidates, AJointThatStopsDeadIsLocked) {
  ClassifierParams prm = defaults();
  prm.locked_max_travel.fill(1e-4);
  prm.locked_onset_speed.fill(0.1);
  Classifier c(1, prm);
  Vec tau(1), z(1), q(1), dq(1);
  double qk = 0;
  for (int64_t k = 0; k < 400; ++k) {
    const bool locked = k >= 200;
    if (!locked) qk += 0.5 * 1e-3;  // 0.5 rad/s, then stopped dead
    tau[0] = 3 * std::sin(0.02 * k);
    z[0] = locked ? tau[0] - 0.8 * std::sin(0.01 * k) : 0.0;  // the lock takes coupling torque
    q[0] = qk;
    dq[0] = locked ? 0.5 * std::exp(-(k - 200) / 30.0) : 0.5;  // the filtered estimate lags
    if (k == 205) c.on_detection(0, k, q[0], dq[0]);
    c.add(k, tau, z, q, dq, k >= 205);
  }
  EXPECT_GT(c.speed_before_stop(0), 0.4);
  const ClassFit f = c.evaluate(0);
  EXPECT_EQ(f.cls, FaultClass::kLocked);
  EXPECT_DOUBLE_EQ(p(f, FaultClass::kFreeSwinging), 0.0);
}

// Held against creep (see Classifier): a joint that stays still while taking a torque that would
// make a free joint creep under the model's smoothed Coulomb friction is locked; the creep is the
// one integrated here from the same torque, a second computation. A still joint taking next to
// no torque gives no such evidence (the true tie's rule decides), and one that moves is not held.
TEST(HeldAgainstCreep, AStillJointTakingATorqueFrictionWouldYieldToIsLocked) {
  const ClassifierParams prm = defaults();
  const int j = 1;  // joint 2: the light one, which a lock on joint 1 drives through the coupling
  const double fs = prm.friction_coulomb[j], vs = prm.coulomb_smoothing;
  const double limit = prm.locked_max_travel[j];
  struct Outcome {
    ClassFit fit;
    double creep;  // integrated here
  };
  const auto run = [&](double amplitude, double motion) {
    Classifier c(2, prm);
    Vec tau(2), z(2), q(2), dq(2);
    double x = 0, lo = 0, hi = 0;
    for (int64_t k = 0; k < 3000; ++k) {
      const double t = k * 1e-3;
      const double coupling = amplitude * fs * std::sin(2 * M_PI * 0.3 * t);
      tau.setConstant(5 * std::sin(2 * t));  // the controller's command: a lock ignores it
      q.setConstant(0.4 + motion * std::sin(t));
      dq.setConstant(motion * std::cos(t));
      z = tau;
      z[j] -= coupling;  // tau - zeta^ = the torque the joint takes
      if (k == 0) c.on_detection(j, k, q[j], dq[j]);
      c.add(k, tau, z, q, dq);
      if (k % prm.decimation == 0 && c.armed(j) && k >= 30) {
        // The creep speed a free joint would have: v_s atanh(c / (f_s (1 + margin))).
        x += vs * std::atanh(std::abs(coupling) / (fs * (1 + prm.locked_creep_friction_margin))) *
             (coupling > 0 ? 1 : -1) * prm.dt * prm.decimation;
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
    }
    return Outcome{c.evaluate(j), hi - lo};
  };
  // Half of f_s, swinging at 0.3 Hz: a free joint 2 would creep about a milliradian each way.
  const Outcome held = run(0.5, 0.0);
  EXPECT_NEAR(held.fit.creep, held.creep, 0.1 * held.creep);
  EXPECT_GE(held.fit.creep, prm.locked_creep_travels * limit);
  EXPECT_EQ(held.fit.cls, FaultClass::kLocked);
  EXPECT_DOUBLE_EQ(p(held.fit, FaultClass::kFreeSwinging), 0.0);
  // A hundredth of f_s: a free joint would not creep a travel limit; friction could hold it.
  const Outcome faint = run(0.01, 0.0);
  EXPECT_LT(faint.fit.creep, prm.locked_creep_travels * limit);
  EXPECT_NE(faint.fit.cls, FaultClass::kLocked);
  EXPECT_GT(p(faint.fit, FaultClass::kFreeSwinging), 0.0);
  // The same torque on a joint that moves: nothing holds it.
  const Outcome moving = run(0.5, 0.05);
  EXPECT_GT(moving.fit.travel, limit);
  EXPECT_NE(moving.fit.cls, FaultClass::kLocked);
}

// The stop test (see Classifier) on joint 2's encoder (its quantum and noise, seeded): a lock at
// 0.1 rad/s stops it within a step and is locked at the first evaluation; a free joint slowed at
// 6 rad/s^2 from 0.14 rad/s (friction and coupling, as measured on a free joint 2 of the sweep)
// coasts 1.6 mrad to rest and does not pass it, however abruptly it seems to stop.
TEST(StopTest, ALockAtSpeedIsToldFromACoastToRest) {
  const ClassifierParams prm = defaults();
  const int j = 1;
  const ConfigBuilder b;
  const double quantum = b.build().plant.sensors.quantum[j];
  const double noise = b.build().plant.sensors.noise_std[j];
  const auto run = [&](auto position) {
    Classifier c(2, prm);
    std::mt19937 rng(11);
    std::normal_distribution<double> n(0, noise);
    Vec tau(2), z(2), q(2), dq(2);
    dq.setZero();
    for (int64_t k = 0; k < 700; ++k) {
      tau.setConstant(2.0);
      z = tau;
      q.setConstant(std::round((position(k * 1e-3) + n(rng)) / quantum) * quantum);
      if (k == 600) c.on_detection(j, k, q[j], dq[j]);
      c.add(k, tau, z, q, dq, k >= 600);
    }
    return std::pair{c.stop_test(j), c.evaluate(j)};
  };
  // Moving at 0.1 rad/s, locked at 0.5 s; detected 100 ms later.
  const auto [lock_stop, lock_fit] = run([](double t) { return 0.3 + 0.1 * std::min(t, 0.5); });
  EXPECT_TRUE(lock_stop);
  EXPECT_EQ(lock_fit.cls, FaultClass::kLocked);
  // From 0.14 rad/s at 0.5 s, slowed at 6 rad/s^2 to rest 23 ms later.
  const auto coast = [](double t) {
    const double v0 = 0.14, a = 6.0, t0 = 0.5, ts = t0 + v0 / a;
    if (t < t0) return 0.3 + v0 * (t - t0);
    const double u = std::min(t, ts) - t0;
    return 0.3 + v0 * u - 0.5 * a * u * u;
  };
  const auto [coast_stop, coast_fit] = run(coast);
  EXPECT_FALSE(coast_stop);
  EXPECT_NE(coast_fit.cls, FaultClass::kLocked);
}

// The incremental fit (running sums, samples kept sorted) against the direct one, evaluate_batch():
// the same class, probabilities and estimates to rounding, on every kind of signature, over
// windows that slide past the 30 s ring (its sums then come from additions and removals, rebuilt
// each time the ring turns over), with pauses, repeated torques (ties of |tau|) and zero torque.
TEST(Incremental, EqualsTheBatchFitToRounding) {
  struct Case {
    const char* name;
    double (*act)(double t, double tau);
    double noise;
  };
  const Case cases[] = {
      {"free", [](double, double) { return 0.0; }, 0.05},
      {"ramp", [](double t, double) { return 0.05 * (t - 1.0); }, 0.05},
      {"saturated", [](double, double tau) { return std::clamp(tau, -1.2, 1.2); }, 0.05},
      {"offset", [](double, double) { return 0.7; }, 0.3},
      {"exact", [](double, double tau) { return tau; }, 0.0},
  };
  // Relative 1e-7, or 1e-6 absolute (N*m for the residuals: an exact fit's residual is rounding,
  // ~1e-7 N*m, summed in another order).
  auto close = [](double a, double b) {
    return a == b || std::abs(a - b) <= 1e-6 + 1e-7 * std::max(std::abs(a), std::abs(b));
  };
  for (const Case& cs : cases) {
    SCOPED_TRACE(cs.name);
    Classifier c(1, defaults());
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0, 1);
    Vec tau(1), z(1), q(1), dq(1);
    int compared = 0;
    for (int64_t k = 0; k < 75000; ++k) {
      const double t = k * 1e-3;
      // Quantized torque (ties of |tau|), zero for a while, and both signs.
      tau[0] = k >= 40000 && k < 41000 ? 0.0 : std::round(30 * 3.0 * std::sin(2 * t)) / 30;
      z[0] = tau[0] - cs.act(t, tau[0]) - cs.noise * noise(rng);
      q[0] = 0.5 * std::sin(t);
      dq[0] = 0.5 * std::cos(t);
      if (k == 1000) c.on_detection(0, k, q[0], dq[0]);
      if (k == 50000) c.pause(0);
      if (k == 52000) c.resume(0, k);
      c.add(k, tau, z, q, dq);
      if (k % 997 != 0 || !c.armed(0)) continue;
      const ClassFit a = c.evaluate(0), b = c.evaluate_batch(0);
      ASSERT_EQ(a.cls, b.cls) << "step " << k;
      if (a.cls == FaultClass::kNone) continue;
      ++compared;
      for (FaultClass f : kFaultClasses) {
        EXPECT_NEAR(p(a, f), p(b, f), 1e-9) << "step " << k << " " << fault_class_name(f);
      }
      for (auto [x, y, what] : {std::tuple{a.slope, b.slope, "slope"},
                                {a.ramp_start, b.ramp_start, "ramp_start"},
                                {a.tau_max, b.tau_max, "tau_max"},
                                {a.rms_free, b.rms_free, "rms_free"},
                                {a.rms_ramp, b.rms_ramp, "rms_ramp"},
                                {a.rms_saturated, b.rms_saturated, "rms_saturated"},
                                {a.t_stat, b.t_stat, "t_stat"},
                                {a.n_eff, b.n_eff, "n_eff"},
                                {a.bic_free, b.bic_free, "bic_free"},
                                {a.bic_ramp, b.bic_ramp, "bic_ramp"},
                                {a.bic_saturated, b.bic_saturated, "bic_saturated"},
                                {a.travel, b.travel, "travel"},
                                {a.creep, b.creep, "creep"}}) {
        EXPECT_TRUE(close(x, y)) << "step " << k << " " << what << ": " << x << " vs " << y;
      }
    }
    EXPECT_GT(compared, 60);
  }
}

}  // namespace
}  // namespace rfdi
