// Whole scenarios through the in-process simulation, checked against the plant's truth and the
// paper's equations.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "common/config/config.h"
#include "common/report/report.h"
#include "common/sim/simulation.h"
#include "tests/common/paper_targets.h"

namespace rfdi {
namespace {

SystemParams load(const std::string& scenario, const std::vector<std::string>& sets = {}) {
  ConfigBuilder b;
  b.add_file("deploy/scenarios/" + scenario + ".pbtxt");  // run from the source tree
  for (const auto& s : sets) b.set(s);
  return b.build();
}

Json run(const SystemParams& p) {
  Simulation sim(p);
  sim.run();
  return make_report(p, "sim", sim.steps_done(), sim.evaluator(), sim.supervisor().record(),
                     sim.identifier().method(), {0.0, p.duration_s, {}});
}

// The fault-free scenario with responses applied, one fault injected.
SystemParams applied(const std::string& seed, const std::string& duration_s, const std::string& fault) {
  ConfigBuilder b;
  b.add_file("deploy/scenarios/fault_free.pbtxt");
  b.set("supervisor.apply_responses=true");
  b.set("run.duration_s=" + duration_s);
  b.set("run.seed=" + seed);
  b.add_fault(fault);
  return b.build();
}

std::vector<std::string> actions_of(const Json& r) {
  std::vector<std::string> out;
  for (const auto& x : r["responses"]) out.push_back(x["action"]);
  return out;
}

std::vector<std::string> committed_classes(const Json& r) {
  std::vector<std::string> out;
  for (const auto& d : r["diagnoses"]) {
    if (d["committed"].get<bool>()) out.push_back(d["class"]);
  }
  return out;
}

TEST(FaultFree, NoDetectionForSeedsOneToTen) {
  for (int seed = 1; seed <= 10; ++seed) {
    const Json r = run(load("fault_free", {"run.seed=" + std::to_string(seed)}));
    EXPECT_TRUE(r["detections"].empty()) << "seed " << seed << ": " << r["detections"].dump();
    EXPECT_TRUE(r["false_alarms"].empty()) << "seed " << seed << ": " << r["false_alarms"].dump();
    EXPECT_LT(r["tracking_rms_error_rad"][0].get<double>(), 0.05);
  }
}

struct PaperCase {
  const char* scenario;
  const char* cls;
};

class PaperScenario : public ::testing::TestWithParam<PaperCase> {};

TEST_P(PaperScenario, MeetsDetectionIdentificationAndClassificationTargets) {
  const PaperCase c = GetParam();
  const SystemParams p = load(c.scenario);
  const Json r = run(p);
  std::map<int, Json> last;
  test::expect_paper_targets(r, c.cls, &last);
  if (HasFatalFailure()) return;
  for (int j = 1; j <= 2; ++j) {
    const FaultSpec& f = p.plant.faults[j - 1];
    if (f.type == FaultType::kRamp) {
      EXPECT_NEAR(last[j]["params"]["slope_nm_per_s"].get<double>(), f.slope, 0.15 * f.slope);
    }
    if (f.type == FaultType::kSaturated) {
      EXPECT_NEAR(last[j]["params"]["tau_max_nm"].get<double>(), f.tau_max, 0.10 * f.tau_max);
    }
  }
  // Advisory: every response recommended, none applied.
  for (const auto& x : r["responses"]) EXPECT_FALSE(x["applied"].get<bool>());
}

INSTANTIATE_TEST_SUITE_P(Seed, PaperScenario,
                         ::testing::Values(PaperCase{"paper_free_swinging", "free_swinging"},
                                           PaperCase{"paper_ramp", "ramp"},
                                           PaperCase{"paper_saturated", "saturated"}),
                         [](const auto& info) { return std::string(info.param.scenario); });

TEST(LockedJoint, DetectedAndClassedLocked) {
  const Json r = run(load("locked_joint"));
  ASSERT_EQ(r["detections"].size(), 1u);
  EXPECT_EQ(r["detections"][0]["joint"], 1);
  ASSERT_FALSE(r["diagnoses"].empty());
  EXPECT_EQ(r["diagnoses"].back()["class"], "locked");
}

TEST(SimultaneousFaults, BothJointsClassedCorrectly) {
  ConfigBuilder b;
  b.add_file("deploy/scenarios/locked_joint.pbtxt");
  b.add_fault("joint=1,type=locked,onset=20");
  b.add_fault("joint=2,type=locked,onset=20");
  const Json r = run(b.build());
  ASSERT_EQ(r["detections"].size(), 2u);
  std::map<int, std::string> last;
  for (const auto& d : r["diagnoses"]) last[d["joint"]] = d["class"];
  EXPECT_EQ(last[1], "locked");
  EXPECT_EQ(last[2], "locked");
}

// Staged: joint 1's saturation is committed at once (the clamp shows) and derated; joint 2's
// free swing is braked provisionally within 100 ms (free-swinging or ramp), probed once the arm
// is at rest (its actuator delivers nothing: it stays still), released at zero command, and
// committed free-swinging (braked again) when it has stayed still longer than the slowest ramp
// would allow.
TEST(Accommodation, DerateThenProvisionalBrakeReleaseWatchAndCommit) {
  const Json r = run(load("accommodation"));
  ASSERT_EQ(r["responses"].size(), 5u) << r["responses"].dump();
  const Json& x = r["responses"];
  EXPECT_EQ(x[0]["action"], "derate");
  EXPECT_FALSE(x[0]["provisional"].get<bool>());
  EXPECT_LT(x[0]["time_scale"].get<double>(), 1.0);
  EXPECT_EQ(x[1]["action"], "brake_hold");
  EXPECT_TRUE(x[1]["provisional"].get<bool>());
  double detected_2 = -1;
  for (const auto& d : r["detections"]) {
    if (d["joint"] == 2) detected_2 = d["t_s"];
  }
  ASSERT_GT(detected_2, 0) << r["detections"].dump();
  EXPECT_LE(x[1]["effective_step"].get<double>() * 1e-3 - detected_2, 0.1);
  EXPECT_EQ(x[2]["action"], "release_probe");
  EXPECT_EQ(x[3]["action"], "release_watch");
  EXPECT_EQ(x[4]["action"], "brake_hold");
  EXPECT_FALSE(x[4]["provisional"].get<bool>());
  for (const auto& e : x) EXPECT_TRUE(e["applied"].get<bool>());
  Json last_2;
  for (const auto& d : r["diagnoses"]) {
    if (d["joint"] == 2) last_2 = d;
  }
  EXPECT_EQ(last_2["class"], "free_swinging") << last_2.dump();
  EXPECT_TRUE(last_2["committed"].get<bool>());
  ASSERT_EQ(r["response_outcomes"].size(), 5u);
  const Json& stop = r["response_outcomes"][1];
  ASSERT_TRUE(stop["time_to_rest_s"].is_number()) << stop.dump();
  EXPECT_LT(stop["time_to_rest_s"].get<double>(), 3.0);
  // The derated arm keeps joint 2 (healthy then) on its trajectory.
  ASSERT_EQ(r["response_outcomes"][0]["healthy_joints"].size(), 1u);
  EXPECT_LT(r["response_outcomes"][0]["healthy_joints"][0]["tracking_rms_error_rad"].get<double>(),
            0.05);
}

// Isolation: joint 1 locking at full speed (1.6 rad/s: the trajectory at twice the seed's
// frequency) makes joint 2's velocity jump, which its filtered estimate follows late; only joint 1
// is flagged, and it is locked.
TEST(Isolation, AJointLockingAtFullSpeedFlagsOnlyItself) {
  for (const double onset : {6.283, 9.425, 12.566}) {  // where dq_d,1 = 1.6 cos(2t) peaks
    ConfigBuilder b;
    b.add_file("deploy/scenarios/fault_free.pbtxt");
    b.set("controller.frequency=2");
    b.set("plant.dq0=1.6,1.6");
    b.set("run.duration_s=" + std::to_string(onset + 6));
    b.add_fault("joint=1,type=locked,onset=" + std::to_string(onset));
    const SystemParams p = b.build();
    Simulation sim(p);
    double speed_at_onset = 0;
    sim.run([&](const StepView& v) {
      if (std::abs(v.sample.t - (onset - 0.001)) < 1e-9) speed_at_onset = std::abs(v.truth.dq[0]);
    });
    const Json r = make_report(p, "sim", sim.steps_done(), sim.evaluator(),
                               sim.supervisor().record(), sim.identifier().method(), {});
    EXPECT_GE(speed_at_onset, 1.5) << "onset " << onset;
    ASSERT_EQ(r["detections"].size(), 1u) << r["detections"].dump();
    EXPECT_EQ(r["detections"][0]["joint"], 1);
    EXPECT_TRUE(r["false_alarms"].empty()) << "onset " << onset << ": " << r["false_alarms"].dump();
    Json last;
    for (const auto& d : r["diagnoses"]) {
      EXPECT_EQ(d["joint"], 1) << d.dump();
      if (d["committed"].get<bool>()) last = d;
    }
    EXPECT_EQ(last["class"], "locked") << last.dump();
  }
}

// With responses applied, a ramp is first braked on a guess (free-swinging and ramp both still
// possible), released at zero command once the arm is at rest, seen moving and committed as a
// ramp: the actuator is then cut.
TEST(Accommodation, AnAppliedRampIsCommittedAsRamp) {
  const Json r = run(applied("3", "70", "joint=1,type=ramp,onset=40,slope=0.05"));
  const std::vector<std::string> committed = committed_classes(r);
  ASSERT_FALSE(committed.empty()) << r["diagnoses"].dump();
  for (const auto& c : committed) EXPECT_EQ(c, "ramp") << r["diagnoses"].dump();
  ASSERT_FALSE(r["responses"].empty());
  EXPECT_EQ(r["responses"].back()["action"], "cut_brake_stop") << r["responses"].dump();
  EXPECT_TRUE(r["responses"].back()["applied"].get<bool>());
}

// A saturation whose clamp (1.11 N*m) is below joint 1's friction: at the first evaluation free-
// swinging is still possible, so the joint is braked; at zero command a saturated actuator
// delivers nothing, as a free-swinging one. The release probe (1.5 f_s, brake off) moves it the
// way it pushes: braked, released at zero command, still: saturated. Checked against the plant's
// truth: the actuator delivered the clamp, not the probe, and the joint moved no more than the
// watch travel plus what the brake lets through.
TEST(Accommodation, AReleaseProbeFindsASaturationThatZeroCommandHides) {
  const SystemParams p = applied("715634130", "36.4", "joint=1,type=saturated,onset=24.381,tau_max=1.10569");
  Simulation sim(p);
  int probe_steps = 0;
  double q_start = NAN, travel = 0, delivered_max = 0, commanded = 0, previous = NAN;
  sim.run([&](const StepView& v) {
    // zeta = tau - tau_act over [k-1, k] (PlantTruth), tau the command answered at k - 1: what
    // the actuator delivered of it.
    if (probe_steps > 0 && previous != 0.0) {
      delivered_max = std::max(delivered_max, std::abs(previous - v.truth.zeta[0]));
    }
    const bool probing = v.supervisor.command().joint[0] == JointAction::kProbe &&
                         v.sample.k >= v.supervisor.command().apply_step;
    previous = probing ? v.command.tau[0] : 0.0;
    if (!probing) return;
    if (probe_steps++ == 0) q_start = v.truth.q[0];
    travel = std::max(travel, std::abs(v.truth.q[0] - q_start));
    commanded = v.command.tau[0];
  });
  const Json r = make_report(p, "sim", sim.steps_done(), sim.evaluator(), sim.supervisor().record(),
                             sim.identifier().method(), {0.0, p.duration_s, {}});
  const std::vector<std::string> expected = {"brake_hold",    "release_probe", "brake_hold",
                                             "release_watch", "brake_hold",    "controlled_stop"};
  EXPECT_EQ(actions_of(r), expected) << r["responses"].dump();
  Json last;
  for (const auto& d : r["diagnoses"]) {
    if (d["joint"] == 1) last = d;
  }
  EXPECT_EQ(last["class"], "saturated") << last.dump();
  EXPECT_TRUE(last["committed"].get<bool>());
  EXPECT_EQ(committed_classes(r).size(), 1u) << "one commitment, the right one";
  ASSERT_GT(probe_steps, 0);
  const double fs = p.model.fs[0];
  EXPECT_NEAR(commanded, 1.5 * fs, 1e-9);  // towards q = 0 from the rest position < 0
  EXPECT_LE(delivered_max, 1.10569 + 1e-6);  // the clamp, not the probe
  EXPECT_GT(delivered_max, 1.10569 - 1e-6);
  EXPECT_LE(travel, p.supervisor.watch_travel[0] + 0.5e-3) << "rad";
}

// A ramp whose torque pushes the way the probe does moves under the probe as a saturated joint
// would; released at zero command after it, it moves on (its actuator pushes on its own): ramp.
TEST(Accommodation, ARampThatMovesWithTheProbeMovesOnAtZeroCommand) {
  const Json r = run(applied("554353524", "17.032", "joint=1,type=ramp,onset=5.032,slope=0.252335221"));
  const std::vector<std::string> expected = {"brake_hold", "release_probe", "brake_hold",
                                             "release_watch", "cut_brake_stop"};
  EXPECT_EQ(actions_of(r), expected) << r["responses"].dump();
  EXPECT_EQ(committed_classes(r), std::vector<std::string>{"ramp"}) << r["diagnoses"].dump();
}

// A ramp pushing against the probe moves the other way: committed ramp at once.
TEST(Accommodation, ARampThatMovesAgainstTheProbeIsARamp) {
  const Json r = run(applied("52195210", "31.409", "joint=1,type=ramp,onset=19.409,slope=0.227634962"));
  const std::vector<std::string> expected = {"brake_hold", "release_probe", "cut_brake_stop"};
  EXPECT_EQ(actions_of(r), expected) << r["responses"].dump();
  EXPECT_EQ(committed_classes(r), std::vector<std::string>{"ramp"}) << r["diagnoses"].dump();
}

// A safe stop is final: a service lost while a joint is probed brakes every joint, and no
// release test or later response lifts a brake. The supervisor is fed the inputs a run of the
// probe scenario gave its own (it decides as that run's did up to the loss), and the loss comes
// 100 ms into the probe.
TEST(Accommodation, NoReleaseTestAfterASafeStop) {
  const SystemParams p = applied("715634130", "36.4", "joint=1,type=saturated,onset=24.381,tau_max=1.10569");
  struct Input {
    JointSample sample;
    DetectorResult detection;
    Signature signature;
  };
  std::vector<Input> inputs;
  Simulation sim(p);
  sim.run([&](const StepView& v) { inputs.push_back({v.sample, v.detection, v.signature}); });
  auto model = make_estimator_model(p);
  Supervisor sup(*model, p.supervisor);
  int64_t probe_from = -1, lost_at = -1;
  size_t responses_at_loss = 0, diagnoses_at_loss = 0;
  for (const Input& in : inputs) {
    const SupervisorStep& out = sup.step(in.sample, in.detection, in.signature);
    if (lost_at >= 0 && out.command) {
      for (int j = 0; j < 2; ++j) {
        EXPECT_TRUE(out.command->joint[j] == JointAction::kBrake ||
                    out.command->joint[j] == JointAction::kCutBrake)
            << "joint " << j + 1 << " at step " << in.sample.k;
      }
      EXPECT_TRUE(out.command->stop);
    }
    if (probe_from < 0 && sup.command().joint[0] == JointAction::kProbe) probe_from = in.sample.k;
    if (probe_from >= 0 && lost_at < 0 && in.sample.k == probe_from + 100) {
      lost_at = in.sample.k;
      const SupervisorStep& lost = sup.service_lost("detector", "no heartbeat for 60 ms", lost_at,
                                                    in.sample.t);
      ASSERT_TRUE(lost.command.has_value());
      EXPECT_EQ(lost.command->joint[0], JointAction::kBrake);
      EXPECT_EQ(lost.command->probe_torque[0], 0.0);
      responses_at_loss = sup.responses().size();
      diagnoses_at_loss = sup.diagnoses().size();
    }
  }
  ASSERT_GE(lost_at, 0) << "the probe never started";
  for (size_t i = responses_at_loss; i < sup.responses().size(); ++i) {
    EXPECT_NE(sup.responses()[i].action, Action::kReleaseProbe);
    EXPECT_NE(sup.responses()[i].action, Action::kReleaseWatch);
  }
  for (size_t i = diagnoses_at_loss; i < sup.diagnoses().size(); ++i) {
    EXPECT_FALSE(sup.diagnoses()[i].committed()) << "a verdict of a test the safe stop ended";
  }
  EXPECT_EQ(sup.command().joint[0], JointAction::kBrake);
  EXPECT_EQ(sup.command().joint[1], JointAction::kBrake);
  // Without the loss the same inputs end in the probe's verdict (the test above): saturated.
  Supervisor free_run(*model, p.supervisor);
  for (const Input& in : inputs) free_run.step(in.sample, in.detection, in.signature);
  EXPECT_EQ(free_run.current_class(0), FaultClass::kSaturated);
}

TEST(Determinism, SameScenarioAndSeedGiveIdenticalReports) {
  const SystemParams p = load("paper_ramp");
  Json a = run(p), b = run(p);
  a.erase("timing");
  b.erase("timing");
  EXPECT_EQ(a.dump(), b.dump());
}

// With ideal sensors and a plant that is exactly the model, eps = F[zeta] (README "How it works"):
// the discrete filter of the true step-averaged zeta, x_k = e^{-b h} x_{k-1} + a (1 - e^{-b h})/b
// zeta_k, is the exact zero-order-hold response. The detector's one approximation is the linear
// interpolation of its smooth input between samples, O(h^2) per step: the test holds it to
// 1e-5 N*m where every joint has moved faster than 0.02 rad/s for the last 30 steps
// (e^{-beta 0.03} = 1 % of any earlier error left). Where a velocity crosses zero, the ideal
// plant's sgn friction switches inside a step while the sampled model switches at a sample, a
// pulse of up to 2 f_s,1 = 3 N*m for part of a step; a joint that stalls (joint 2 at the ramp
// onset) chatters for several steps. The bound everywhere is 1.2e-2 N*m, four such one-step
// pulses (alpha 2 f_s,1 h = 3e-3 each), against faults that reach ~0.2 N*m.
TEST(IdealResidual, MatchesFilteredTrueFaultTorque) {
  ConfigBuilder b;
  b.add_text(R"(run { scenario: "ideal" duration_s: 12 }
                plant { ideal: true sensors { ideal: true } }
                robot { coulomb_smoothing: 0 }
                supervisor { apply_responses: false })",
             "ideal");
  b.add_fault("joint=1,type=saturated,onset=5,tau_max=2.5");
  b.add_fault("joint=2,type=ramp,onset=8,slope=0.5");
  const SystemParams p = b.build();
  Simulation sim(p);
  const double a = std::exp(-p.detector.beta * p.dt);
  const double g = p.detector.alpha * (1 - a) / p.detector.beta;
  Vec ref = Vec::Zero(2);
  double moving_peak = 0, peak = 0, ref_peak = 0;
  int moving_for = 0;
  int64_t moving_samples = 0;
  sim.run([&](const StepView& v) {
    if (v.sample.k > 0) ref = a * ref + g * v.truth.zeta;
    moving_for = v.truth.dq.cwiseAbs().minCoeff() > 0.02 ? moving_for + 1 : 0;
    for (int i = 0; i < 2; ++i) {
      const double e = std::abs(v.detection.eps[i] - ref[i]);
      peak = std::max(peak, e);
      if (moving_for >= 30) moving_peak = std::max(moving_peak, e);
      ref_peak = std::max(ref_peak, std::abs(ref[i]));
    }
    moving_samples += moving_for >= 30;
  });
  EXPECT_GT(moving_samples, 8000);
  EXPECT_LT(moving_peak, 1e-5);
  EXPECT_LT(peak, 1.2e-2);
  EXPECT_GT(ref_peak, 0.1);  // the faults did show
}

}  // namespace
}  // namespace rfdi
