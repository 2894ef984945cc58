// The Monte-Carlo sweep (common/sim/sweep.h): its cases, its metrics on hand-made inputs, its
// determinism, and the small sweep against the targets.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <iostream>
#include <set>
#include <thread>
#include <tuple>

#include "common/sim/sweep.h"

namespace rfdi {
namespace {

SweepPeaks flat_peaks(double tau) {
  SweepPeaks p{};
  for (auto& c : p) c.fill(tau);
  return p;
}

// Runs `cases` on `jobs` threads, each result at its case's position.
std::vector<CaseResult> run_parallel(const SweepBase& base, const std::vector<SweepCase>& cases,
                                     int jobs) {
  std::vector<CaseResult> results(cases.size());
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j) {
    pool.emplace_back([&] {
      for (size_t i = next++; i < cases.size(); i = next++) results[i] = run_case(base, cases[i]);
    });
  }
  for (auto& t : pool) t.join();
  return results;
}

std::string describe(const SweepCase& c) {
  std::string s = std::string(kind_name(c.kind)) + "/" + std::string(condition_name(c.condition)) +
                  (c.applied ? "/applied" : "/advisory") + "/seed " + std::to_string(c.seed);
  for (const auto& f : c.faults) {
    s += " j" + std::to_string(f.joint + 1) + ":" + std::string(fault_type_name(f.type)) + "@" +
         std::to_string(f.onset_s);
  }
  return s;
}

TEST(SweepCases, DependOnlyOnTheSeedAndTheIndex) {
  const SweepPeaks peaks = flat_peaks(2.0);
  const auto a = standard_cases(7, peaks), b = standard_cases(7, peaks);
  const auto other = standard_cases(8, peaks);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), other.size());
  EXPECT_GE(a.size(), 1000u);
  EXPECT_LE(a.size(), 1500u);
  int differ = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].index, static_cast<int>(i));
    EXPECT_EQ(describe(a[i]), describe(b[i]));
    differ += describe(a[i]) != describe(other[i]);
  }
  EXPECT_GT(differ, static_cast<int>(a.size()) / 2) << "another seed draws other parameters";
}

TEST(SweepCases, CoverEveryClassJointConditionAndMode) {
  const SweepPeaks peaks = flat_peaks(2.0);
  for (const auto& cases : {standard_cases(1, peaks), small_cases(1, peaks)}) {
    std::set<std::tuple<int, int, int, bool>> singles;  // type, joint, condition, applied
    std::set<std::pair<SweepKind, bool>> kinds;
    for (const SweepCase& c : cases) {
      kinds.insert({c.kind, c.applied});
      double last = 0;
      for (const SweepFault& f : c.faults) {
        EXPECT_GE(f.onset_s, 3.0);
        EXPECT_LE(f.onset_s, 30.0);
        EXPECT_EQ(f.onset_s, std::round(f.onset_s * 1e3) / 1e3) << "on the 1 ms grid";
        last = std::max(last, f.onset_s);
        if (f.type == FaultType::kRamp) {
          EXPECT_GE(std::abs(f.slope), 0.02);
          EXPECT_LE(std::abs(f.slope), 0.3);
        }
        if (f.type == FaultType::kSaturated) {
          EXPECT_GE(f.tau_max_fraction, 0.3);
          EXPECT_LE(f.tau_max_fraction, 0.95);
          EXPECT_DOUBLE_EQ(f.tau_max, 2.0 * f.tau_max_fraction);
        }
      }
      EXPECT_NEAR(c.duration_s, c.faults.empty() ? 30.0 : last + 12.0, 1e-9);
      if (c.kind == SweepKind::kStaggered) {
        ASSERT_EQ(c.faults.size(), 2u);
        EXPECT_NE(c.faults[0].joint, c.faults[1].joint);
        const double gap = c.faults[1].onset_s - c.faults[0].onset_s;
        EXPECT_GE(gap, 2.0 - 1e-9);
        EXPECT_LE(gap, 5.0 + 1e-9);
      }
      if (c.kind == SweepKind::kSingle) {
        singles.insert({static_cast<int>(c.faults[0].type), c.faults[0].joint,
                        static_cast<int>(c.condition), c.applied});
      }
    }
    for (SweepKind k : {SweepKind::kFaultFree, SweepKind::kSingle, SweepKind::kSimultaneous,
                        SweepKind::kStaggered}) {
      EXPECT_TRUE(kinds.count({k, false}) && kinds.count({k, true})) << kind_name(k);
    }
    const int conditions = cases.size() > 100 ? kSweepConditionCount : 1;
    for (int t = 0; t < 4; ++t) {
      for (int j = 0; j < kSweepJoints; ++j) {
        for (int c = 0; c < conditions; ++c) {
          for (bool applied : {false, true}) {
            EXPECT_TRUE(singles.count({t, j, c, applied}))
                << "type " << t << " joint " << j << " condition " << c << " applied " << applied;
          }
        }
      }
    }
  }
}

Diagnosis diag(int joint, FaultClass cls, double t, double slope = 0.0) {
  Diagnosis d;
  d.joint = joint;
  d.cls = cls;
  d.t = t;
  d.fit.slope = slope;
  return d;
}

TEST(ClassHistory, CountsChangesOnlyBetweenCommittedDiagnoses) {
  using C = FaultClass;
  const std::vector<Diagnosis> d = {
      diag(0, C::kUndetermined, 10.0), diag(1, C::kLocked, 10.1),  // other joint
      diag(0, C::kRamp, 10.2, 0.1),    diag(0, C::kUndetermined, 10.3),
      diag(0, C::kRamp, 10.4, 0.2),    diag(0, C::kSaturated, 10.5),
      diag(0, C::kUndetermined, 10.6), diag(0, C::kRamp, 10.7, 0.3),
      diag(0, C::kRamp, 10.8, 0.4)};
  const ClassHistory h = class_history(d, 0, 0.0);
  EXPECT_EQ(h.first, C::kRamp);
  EXPECT_DOUBLE_EQ(h.t_first, 10.2);
  EXPECT_EQ(h.last, C::kRamp);
  EXPECT_DOUBLE_EQ(h.t_last, 10.7) << "the final class committed for the last time";
  EXPECT_EQ(h.changes, 2) << "ramp -> saturated -> ramp; undetermined counts for nothing";
  EXPECT_DOUBLE_EQ(h.fit.slope, 0.4);

  const ClassHistory later = class_history(d, 0, 10.45);
  EXPECT_EQ(later.first, C::kSaturated);
  EXPECT_EQ(later.changes, 1);

  const ClassHistory never = class_history({diag(0, C::kUndetermined, 1.0)}, 0, 0.0);
  EXPECT_EQ(never.first, C::kNone);
  EXPECT_EQ(never.last, C::kNone);
  EXPECT_TRUE(std::isnan(never.t_first));
  EXPECT_EQ(never.changes, 0);
}

struct Step {
  PlantTruth truth;
  DetectorResult det;
  TorqueCommand cmd;
  Step() {
    truth.zeta = truth.dq = Vec::Zero(2);
    det.eps = Vec::Zero(2);
  }
};

TEST(CaseMeter, DelaysIsolationErrorsAndFalseAlarms) {
  Vec mu(2);
  mu << 0.04, 0.01;
  SweepFault f;
  f.joint = 0;
  f.type = FaultType::kSaturated;
  f.onset_s = 1.0;
  CaseMeter m({f}, mu, 0.1, 0.001);
  Step s;
  for (int k = 0; k <= 1200; ++k) {
    const double t = k * 1e-3;
    s.det.new_detection.fill(false);
    s.truth.dq[0] = 0.3;
    // The saturation bites at 1.05 s (|zeta| > mu only then, 0.1 |zeta| > mu from 1.055 s),
    // detected at 1.06 s.
    s.truth.zeta[0] =
        t >= 1.055 - 1e-9 ? 0.5 : (t >= 1.05 - 1e-9 ? 0.1 : (t >= 1.0 - 1e-9 ? 0.02 : 0.0));
    if (k == 500) s.det.new_detection[1] = true;   // no fault anywhere: false alarm
    if (k == 1060) s.det.new_detection[0] = true;  // the fault
    if (k == 1100) s.det.new_detection[1] = true;  // joint 0's fault active: isolation error
    s.det.eps[1] = k == 500 ? 0.005 : 0.0;  // half of mu_2, while nothing is faulty
    s.det.eps[0] = k >= 1000 ? 1.0 : 0.0;   // the fault's own residual: not counted
    s.truth.held[0] = k >= 1090;
    s.cmd.brake[0] = k >= 1080;  // braked (engaged) before it is held
    m.add(t, s.truth, s.det, s.cmd);
  }
  const CaseMeter::Joint& j = m.joint(0);
  EXPECT_NEAR(j.t_exceed, 1.05, 1e-9);
  EXPECT_NEAR(j.t_exceed_filtered, 1.055, 1e-9);
  EXPECT_NEAR(j.t_detect, 1.06, 1e-9);
  EXPECT_NEAR(j.t_held, 1.08, 1e-9);
  EXPECT_TRUE(j.moving_at_onset);
  EXPECT_FALSE(j.held_at_onset);
  EXPECT_EQ(m.false_alarms(), 1);
  EXPECT_EQ(m.isolation_errors(), 1);
  // Fault-free until the onset at 1 s: 1000 steps (0 .. 0.999 s), eps 0 there.
  EXPECT_NEAR(m.fault_free_s(), 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(m.fault_free_peak()[0], 0.0);
  EXPECT_DOUBLE_EQ(m.fault_free_peak()[1], 0.5);

  SweepCase c;
  c.kind = SweepKind::kSingle;
  c.applied = true;
  f.tau_max = 0.8;
  c.faults = {f};
  Diagnosis d = diag(0, FaultClass::kSaturated, 1.5);
  d.fit.tau_max = 0.76;
  IdentificationRecord w;
  w.joint = 0;
  w.sum_err2 = 4.0;
  w.sum_fault2 = 400.0;
  w.samples = 100;
  const CaseResult r = make_result(c, m, {d}, {w});
  const JointResult& jr = r.joints[0];
  ASSERT_TRUE(jr.faulty);
  EXPECT_FALSE(r.joints[1].faulty);
  EXPECT_NEAR(jr.delay_ms, 60.0, 1e-6);
  EXPECT_NEAR(jr.delay_mu_ms, 10.0, 1e-6);
  EXPECT_NEAR(jr.delay_mu_filtered_ms, 5.0, 1e-6);
  EXPECT_NEAR(jr.safe_ms, 20.0, 1e-6);
  EXPECT_NEAR(jr.time_to_final_ms, 440.0, 1e-6);
  EXPECT_TRUE(jr.final_right());
  EXPECT_NEAR(jr.fit_rel_error, 0.05, 1e-12);
  EXPECT_NEAR(jr.ident_rel_rms, 0.1, 1e-12);
  EXPECT_EQ(r.false_alarms, 1);
  EXPECT_EQ(r.isolation_errors, 1);
}

TEST(Percentile, InterpolatesBetweenOrderStatistics) {
  EXPECT_TRUE(std::isnan(percentile({}, 0.5)));
  EXPECT_DOUBLE_EQ(percentile({3.0}, 0.9), 3.0);
  EXPECT_DOUBLE_EQ(percentile({4.0, 1.0, 3.0, 2.0}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(percentile({10, 1, 2, 3, 4, 5, 6, 7, 8, 9, 0}, 0.9), 9.0);
  EXPECT_DOUBLE_EQ(percentile({1.0, 2.0}, 0.9), 1.9);
}

TEST(Summary, CountsConfusionRatesAndTargets) {
  std::vector<SweepCase> cases;
  std::vector<CaseResult> results;
  // Advisory: 3 ramp joints (final: ramp, ramp, saturated), 1 locked never committed.
  auto add = [&](FaultType type, FaultClass first, FaultClass final_cls, int changes,
                 bool detectable = true) {
    SweepCase c;
    c.index = static_cast<int>(cases.size());
    c.kind = SweepKind::kSingle;
    SweepFault f;
    f.type = type;
    f.onset_s = 5.0;
    c.faults = {f};
    CaseResult r;
    r.index = c.index;
    JointResult& j = r.joints[0];
    j.faulty = true;
    j.fault = f;
    j.detected = detectable;
    j.detectable = detectable;
    j.delay_mu_ms = 10.0 * (c.index + 1);
    j.first_class = first;
    j.final_class = final_cls;
    j.class_changes = changes;
    cases.push_back(c);
    results.push_back(r);
  };
  add(FaultType::kRamp, FaultClass::kRamp, FaultClass::kRamp, 0);
  add(FaultType::kRamp, FaultClass::kSaturated, FaultClass::kRamp, 1);
  add(FaultType::kRamp, FaultClass::kUnknown, FaultClass::kSaturated, 2);
  add(FaultType::kLocked, FaultClass::kNone, FaultClass::kNone, 0);
  // A saturation that never bites: counted apart, in no rate.
  add(FaultType::kSaturated, FaultClass::kNone, FaultClass::kNone, 0, false);
  SweepCase ff;
  ff.index = static_cast<int>(cases.size());
  cases.push_back(ff);
  CaseResult ffr;
  ffr.index = ff.index;
  ffr.false_alarms = 2;
  results.push_back(ffr);

  const SweepSummary s = summarize(cases, results);
  const SweepStats& a = s.modes[0];
  EXPECT_EQ(a.runs, 6);
  EXPECT_EQ(a.fault_free_runs, 1);
  EXPECT_EQ(a.faulty_joints, 4);
  EXPECT_EQ(a.undetectable_joints, 1);
  const int ramp = fault_type_index(FaultType::kRamp);
  const int locked = fault_type_index(FaultType::kLocked);
  EXPECT_EQ(a.final_confusion[ramp][confusion_column(FaultClass::kRamp)], 2);
  EXPECT_EQ(a.final_confusion[ramp][confusion_column(FaultClass::kSaturated)], 1);
  EXPECT_EQ(a.final_confusion[locked][confusion_column(FaultClass::kNone)], 1);
  EXPECT_EQ(a.first_confusion[ramp][confusion_column(FaultClass::kUnknown)], 1);
  EXPECT_EQ(a.first_confusion[ramp][confusion_column(FaultClass::kSaturated)], 1);
  EXPECT_EQ(a.first_confusion[ramp][confusion_column(FaultClass::kRamp)], 1);
  EXPECT_EQ(confusion_column(FaultClass::kUndetermined), confusion_column(FaultClass::kNone));
  EXPECT_EQ(a.final_right, 2);
  EXPECT_EQ(a.first_right, 1);
  EXPECT_DOUBLE_EQ(a.final_right_pct(), 50.0);
  EXPECT_DOUBLE_EQ(a.changes_mean, 0.75);
  EXPECT_EQ(a.changes_max, 2);
  EXPECT_EQ(a.false_alarms, 2);
  EXPECT_EQ(a.fault_free_false_alarms, 2);
  EXPECT_EQ(a.by_class[ramp].delay_mu_ms.n, 3);
  EXPECT_DOUBLE_EQ(a.by_class[ramp].delay_mu_ms.p50, 20.0);
  EXPECT_EQ(s.modes[1].runs, 0);

  const SweepTarget* t = s.target("advisory.final_class_right");
  ASSERT_NE(t, nullptr);
  EXPECT_FALSE(t->met);
  EXPECT_DOUBLE_EQ(t->value, 50.0);
  ASSERT_NE(s.target("advisory.false_alarms"), nullptr);
  EXPECT_FALSE(s.target("advisory.false_alarms")->met);
  ASSERT_NE(s.target("advisory.isolation_errors"), nullptr);
  EXPECT_TRUE(s.target("advisory.isolation_errors")->met);
  // No applied case: the "whenever" targets hold vacuously, the rates have no data.
  EXPECT_TRUE(s.target("applied.staggered_second_classed")->met);
  EXPECT_FALSE(s.target("applied.final_class_right")->met);

  const std::string csv = cases_csv(cases, results);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 7);
  EXPECT_NE(summary_markdown(s, {}).find("| ramp | 0 | 0 | 2 | 1 | 0 | 0 |"), std::string::npos)
      << summary_markdown(s, {});
}

TEST(SweepDeterminism, SameResultsTwiceAndOnAnyNumberOfThreads) {
  const SweepBase base;  // run from the source tree
  const std::vector<SweepCase> all = small_cases(3, peak_torques(base));
  std::vector<SweepCase> three;
  for (const SweepCase& c : all) {  // a ramp, a staggered double (applied), a fault-free run
    const bool ramp = c.kind == SweepKind::kSingle && c.faults[0].type == FaultType::kRamp;
    if ((ramp && three.empty()) || (c.kind == SweepKind::kStaggered && c.applied) ||
        (c.kind == SweepKind::kFaultFree && three.size() == 2)) {
      three.push_back(c);
    }
  }
  ASSERT_EQ(three.size(), 3u);
  std::vector<CaseResult> first, second;
  for (const auto& c : three) first.push_back(run_case(base, c));
  for (const auto& c : three) second.push_back(run_case(base, c));
  const std::vector<CaseResult> threaded = run_parallel(base, three, 3);
  const std::string a = cases_csv(three, first, false);
  EXPECT_EQ(a, cases_csv(three, second, false));
  EXPECT_EQ(a, cases_csv(three, threaded, false));
  EXPECT_TRUE(first[0].joints[0].faulty || first[0].joints[1].faulty);
  EXPECT_GT(first[0].steps, 0);
}

// The tie rule in the scoring: a locked joint whose free-swinging twin (the same case with that
// fault free-swinging) never moves one encoder count is a true tie, and free-swinging counts as
// right for it; a joint that locks while moving is not, and free-swinging is then wrong.
TEST(TrueTie, OnlyWhenTheFreeSwingingTwinWouldNotMoveACount) {
  const SweepBase base;
  const std::vector<SweepCase> cases = standard_cases(1, peak_torques(base));
  // Standard sweep cases (seed 1): 56, joint 1 locks while moving (its free twin swings 0.15 rad);
  // 858, joint 2 locks as joint 1 goes free-swinging, and its free twin moves 1e-5 rad.
  const CaseResult moving = run_case(base, cases.at(56)), still = run_case(base, cases.at(858));
  const JointResult& m = moving.joints[0];
  ASSERT_EQ(m.fault.type, FaultType::kLocked);
  EXPECT_GT(m.free_travel, 1e-2);  // rad: the free twin swings
  EXPECT_FALSE(m.true_tie);
  const JointResult& s = still.joints[1];
  ASSERT_EQ(s.fault.type, FaultType::kLocked);
  const double count = 2 * M_PI / (4096 * 28);  // joint 2's encoder count (defaults.pbtxt)
  EXPECT_LE(s.free_travel, count);
  EXPECT_TRUE(s.true_tie);
  // The scoring itself, on copies with another diagnosis.
  JointResult tie = s, no_tie = m;
  for (JointResult* j : {&tie, &no_tie}) j->final_class = j->first_class = FaultClass::kFreeSwinging;
  EXPECT_TRUE(tie.final_right() && tie.first_right());
  EXPECT_FALSE(no_tie.final_right() || no_tie.first_right());
  tie.final_class = FaultClass::kLocked;  // the true class stays right
  EXPECT_TRUE(tie.final_right());
  tie.final_class = FaultClass::kRamp;
  EXPECT_FALSE(tie.final_right());
}

// The standard sweep (the README's table, ./deploy/sweep.sh) against every target. About 25 s
// on two cores.
TEST(StandardSweep, MeetsEveryTarget) {
  const SweepBase base;
  const std::vector<SweepCase> cases = standard_cases(1, peak_torques(base));
  const int jobs = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const SweepSummary s = summarize(cases, run_parallel(base, cases, jobs));
  ASSERT_EQ(s.targets.size(), 20u);
  for (const SweepTarget& t : s.targets) {
    EXPECT_TRUE(t.met) << t.description << ": " << t.figure << ", limit "
                       << (t.at_most ? "<= " : ">= ") << t.limit;
  }
}

// The small sweep's 82 runs against the targets they meet, and regression bounds where their
// few joints miss what the standard sweep meets (one joint is 3 % of a rate here; a p90 of 9
// joints is their second worst), named as such.
TEST(SmallSweep, MeetsTheTargetsAndHoldsTheFloors) {
  const SweepBase base;
  const std::vector<SweepCase> cases = small_cases(1, peak_torques(base));
  const int jobs = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const std::vector<CaseResult> results = run_parallel(base, cases, jobs);
  const SweepSummary s = summarize(cases, results);
  std::cout << summary_markdown(s, {"sweep_test SmallSweep.MeetsTargets", "", "small", 1, jobs, 0});
  auto expect = [&s](const std::string& id) {
    const SweepTarget* t = s.target(id);
    ASSERT_NE(t, nullptr) << id;
    EXPECT_TRUE(t->met) << t->description << ": " << t->figure << ", limit "
                        << (t->at_most ? "<= " : ">= ") << t->limit;
  };
  auto floor = [&s](const std::string& id, double at_least) {
    const SweepTarget* t = s.target(id);
    ASSERT_NE(t, nullptr) << id;
    EXPECT_GE(t->value, at_least) << t->description << " (regression floor, target " << t->limit
                                  << "): " << t->figure;
  };
  auto ceiling = [&s](const std::string& id, double at_most) {
    const SweepTarget* t = s.target(id);
    ASSERT_NE(t, nullptr) << id;
    EXPECT_LE(t->value, at_most) << t->description << " (regression ceiling, target "
                                 << t->limit << "): " << t->figure;
  };
  // Met on the standard sweep, not on these few joints: the bounds (what they reach now).
  floor("advisory.first_committed_right", 94.0);    // 35 of 37
  floor("applied.final_class_right", 94.0);         // 33 of 35
  ceiling("advisory.ramp_slope_error_p90", 6.0);   // 5.34 % on 9 ramps
  ceiling("advisory.identification_p90.saturated", 0.08);  // 0.075 on 9 saturated joints
  // Met: the targets.
  expect("advisory.final_class_right");
  expect("advisory.tau_max_error_p90");
  expect("advisory.class_changes");
  expect("advisory.isolation_errors");
  expect("advisory.false_alarms");
  expect("applied.safe_within_100ms");
  expect("applied.staggered_second_classed");
  expect("advisory.delay_mu_p50.free_swinging");
  expect("advisory.delay_mu_p90.free_swinging");
  expect("advisory.delay_mu_p50.locked");
  expect("advisory.delay_mu_p90.locked");
  expect("advisory.delay_mu_p50.saturated");
  expect("advisory.delay_mu_p90.saturated");
  expect("advisory.identification_p90.free_swinging");
  expect("advisory.identification_p90.locked");
  expect("advisory.identification_p90.ramp");
  EXPECT_EQ(s.targets.size(), 20u);
}

}  // namespace
}  // namespace rfdi
