// The rules rfdi sim and the services share (common/rules, common/dds/peer_watch.h, the
// detector's and the identifier's gap and brake rules, the supervisor's service losses), each
// checked against a second computation or the behaviour its comment states.
#include <gtest/gtest.h>

#include <set>

#include "common/config/config.h"
#include "common/dds/peer_watch.h"
#include "common/rules/command_schedule.h"
#include "common/rules/step_join.h"
#include "common/sim/simulation.h"

namespace rfdi {
namespace {

using namespace std::chrono_literals;

AccommodationCommand cmd_at(int64_t apply_step, double scale) {
  AccommodationCommand c;
  c.apply_step = apply_step;
  c.time_scale = scale;
  return c;
}

// --- CommandSchedule ---------------------------------------------------------------------------

TEST(CommandSchedule, AppliesInOrderOfIssueFromTheDeclaredStep) {
  CommandSchedule s(2);
  EXPECT_EQ(s.add(1, cmd_at(10, 0.9)), CommandSchedule::Add::kNew);
  EXPECT_EQ(s.add(2, cmd_at(10, 0.8)), CommandSchedule::Add::kNew);
  EXPECT_EQ(s.add(3, cmd_at(12, 0.7)), CommandSchedule::Add::kNew);
  std::vector<double> applied;
  const auto take = [&](uint32_t, const AccommodationCommand& c) { applied.push_back(c.time_scale); };
  EXPECT_EQ(s.apply_due(9, take), 0);
  EXPECT_EQ(s.apply_due(10, take), 2);
  EXPECT_EQ(applied, (std::vector<double>{0.9, 0.8}));
  EXPECT_EQ(s.apply_due(11, take), 0);
  EXPECT_EQ(s.apply_due(13, take), 1);  // a step that passed: applies now
  EXPECT_EQ(applied.back(), 0.7);
  EXPECT_EQ(s.applied(), 3u);
}

TEST(CommandSchedule, RepeatsAreIgnoredAndAForgedSequenceNumberCannotHoldBackRealCommands) {
  CommandSchedule s(2);
  ASSERT_EQ(s.add(1, cmd_at(5, 0.9)), CommandSchedule::Add::kNew);
  EXPECT_EQ(s.add(1, cmd_at(5, 0.1)), CommandSchedule::Add::kRepeat);
  std::string why;
  EXPECT_EQ(s.add(0xFFFFFFFFu, cmd_at(5, 0.0), &why), CommandSchedule::Add::kRejected);
  EXPECT_NE(why.find("4294967295"), std::string::npos) << why;
  EXPECT_EQ(s.add(0, cmd_at(5, 0.0), &why), CommandSchedule::Add::kRejected);
  ASSERT_EQ(s.add(2, cmd_at(6, 0.5)), CommandSchedule::Add::kNew);
  std::vector<uint32_t> seqs;
  s.apply_due(100, [&](uint32_t seq, const AccommodationCommand&) { seqs.push_back(seq); });
  EXPECT_EQ(seqs, (std::vector<uint32_t>{1, 2}));
}

TEST(CommandSchedule, LockstepWaitsForTheSupervisorsProgressAndItsCommands) {
  CommandSchedule s(2);
  EXPECT_TRUE(s.caught_up(1, -1, 0));   // k - L < 0: nothing can be in force yet
  EXPECT_FALSE(s.caught_up(5, 2, 0));   // the supervisor has processed 2 < 5 - 2
  EXPECT_TRUE(s.caught_up(5, 3, 0));
  EXPECT_FALSE(s.caught_up(5, 3, 1));   // it counts a command not yet here
  (void)s.add(1, cmd_at(5, 0.5));
  EXPECT_TRUE(s.caught_up(5, 3, 1));
  s.cut_off();  // the controller took over: it no longer waits
  EXPECT_TRUE(s.caught_up(100, -1, 7));
  EXPECT_EQ(s.add(2, cmd_at(6, 0.5)), CommandSchedule::Add::kRepeat);  // heard, not obeyed
  EXPECT_EQ(s.apply_due(1000, [](uint32_t, const AccommodationCommand&) { FAIL(); }), 0);
}

TEST(CommandSchedule, SafeStopBrakesEveryJointAndKeepsTheRest) {
  AccommodationCommand in_force = cmd_at(3, 0.6);
  in_force.joint[0] = JointAction::kCut;
  const AccommodationCommand s = make_safe_stop(in_force, 2, 40);
  EXPECT_EQ(s.joint[0], JointAction::kBrake);
  EXPECT_EQ(s.joint[1], JointAction::kBrake);
  EXPECT_EQ(s.joint[2], JointAction::kTrack);  // not a joint of this arm
  EXPECT_TRUE(s.stop);
  EXPECT_EQ(s.apply_step, 40);
  EXPECT_EQ(s.time_scale, 0.6);
}

TEST(CommandWatchdog, TripsOnTheLimitthMissInARowAndLatches) {
  CommandWatchdog w(3);
  EXPECT_FALSE(w.step(false, 0));
  EXPECT_FALSE(w.step(false, 1));
  EXPECT_FALSE(w.step(true, 2));  // the run of misses ends
  EXPECT_FALSE(w.step(false, 3));
  EXPECT_FALSE(w.step(false, 4));
  EXPECT_TRUE(w.step(false, 5));  // third in a row
  EXPECT_EQ(w.tripped_at(), 5);
  EXPECT_FALSE(w.step(false, 6));  // trips once
  EXPECT_FALSE(w.step(true, 7));
  EXPECT_TRUE(w.tripped());        // latched
  EXPECT_EQ(w.misses(), 6u);
  EXPECT_EQ(w.longest_run(), 4u);
  EXPECT_EQ(w.longest_run_end(), 6);
  TorqueCommand c;
  c.tau = Vec::Constant(2, 5.0);
  w.enforce(c, 2);
  EXPECT_EQ(c.tau.norm(), 0.0);
  EXPECT_TRUE(c.brake[0] && c.brake[1]);
}

// --- StepJoin -----------------------------------------------------------------------------------

TEST(StepJoin, JoinsTwoStreamsInStepOrderWhateverTheArrivalOrder) {
  StepJoin<int, double> j(StepPace{100, kMaxUnpacedRate, 20}, 16);
  EXPECT_EQ(j.put<1>(0, 0.5, 0.0), "");
  EXPECT_EQ(j.next(), -1);  // stream 0 lacks step 0
  EXPECT_EQ(j.put<0>(1, 11, 0.0), "");
  EXPECT_EQ(j.put<0>(0, 10, 0.0), "");
  ASSERT_EQ(j.next(), 0);
  EXPECT_EQ(j.get<0>(0), 10);
  EXPECT_EQ(j.get<1>(0), 0.5);
  j.done(0);
  EXPECT_EQ(j.next(), -1);  // step 1 lacks stream 1, which has not passed it
  EXPECT_EQ(j.skipped(), 0);
}

TEST(StepJoin, RejectsPastDuplicateOutsideTheRunAndImplausiblyFarAhead) {
  StepJoin<int> j(StepPace{1000, 1000.0, 20}, 64);  // paced at 1 kHz
  ASSERT_EQ(j.put<0>(0, 1, 10.0), "");
  ASSERT_EQ(j.next(), 0);
  j.done(0);
  EXPECT_NE(j.put<0>(0, 1, 10.0).find("already past"), std::string::npos);
  ASSERT_EQ(j.put<0>(1, 1, 10.001), "");
  EXPECT_NE(j.put<0>(1, 1, 10.001).find("second sample"), std::string::npos);
  EXPECT_NE(j.put<0>(1000, 1, 10.002).find("outside the run"), std::string::npos);
  EXPECT_NE(j.put<0>(-1, 1, 10.002).find("outside the run"), std::string::npos);
  // 1 ms after step 1: at most 1 + 1 + 1 + 20 = 23.
  EXPECT_EQ(j.put<0>(23, 1, 10.002), "");
  EXPECT_NE(j.put<0>(124, 1, 10.002).find("implausibly far ahead"), std::string::npos);
  // A second later, 1000 steps more are plausible (a stall of the reader).
  EXPECT_EQ(j.put<0>(900, 1, 11.1), "");
}

TEST(StepJoin, AReaderThatStalledTakesTheStepsThePlantSaysItMadeMeanwhile) {
  // The reader stalled 2 s: the last sample from before the stall is taken only after it, at
  // 12.0 s, and the next one it holds is 2000 steps further. By the arrival times alone that
  // jump is implausible; by the plant's heartbeat (step 2100 at 11.99 s) it is not.
  StepJoin<int> alone(StepPace{100000, 1000.0, 20}, 4096), told(StepPace{100000, 1000.0, 20}, 4096);
  for (auto* j : {&alone, &told}) ASSERT_EQ(j->put<0>(100, 0, 12.0), "");
  told.set_reference(2100, 11.99);
  EXPECT_NE(alone.put<0>(2101, 0, 12.0).find("implausibly far ahead"), std::string::npos);
  EXPECT_EQ(told.put<0>(2101, 0, 12.0), "");
  // The plant's word reaches only as far as its pace: 100 steps past it is still refused.
  EXPECT_NE(told.put<0>(2230, 0, 12.0).find("implausibly far ahead"), std::string::npos);
}

TEST(StepJoin, ResynchronisesToTheEarliestCompleteStepOnceEveryStreamHasPassedAGap) {
  StepJoin<int, int> j(StepPace{1000, kMaxUnpacedRate, 20}, 64);
  for (int64_t k : {0, 1, 2}) {
    ASSERT_EQ(j.put<0>(k, 0, 0.0), "");
    ASSERT_EQ(j.put<1>(k, 0, 0.0), "");
  }
  for (int i = 0; i < 3; ++i) j.done(j.next());
  // Stream 1 loses steps 3..5; stream 0 has them all.
  for (int64_t k = 3; k <= 8; ++k) ASSERT_EQ(j.put<0>(k, 0, 0.0), "");
  EXPECT_EQ(j.next(), -1);  // stream 1 has not passed step 3 yet: it may still come
  ASSERT_EQ(j.put<1>(6, 0, 0.0), "");
  EXPECT_EQ(j.next(), 6);
  EXPECT_EQ(j.skipped(), 3);
  EXPECT_EQ(j.gaps(), 1);
  EXPECT_EQ(j.last_gap_from(), 3);
}

TEST(StepJoin, AStreamThatStoppedDoesNotStopTheOthersBeingTaken) {
  StepJoin<int, int> j(StepPace{100000, kMaxUnpacedRate, 20}, 16);
  // Stream 1 never delivers; stream 0 runs far past the rings' capacity.
  for (int64_t k = 0; k < 100; ++k) ASSERT_EQ(j.put<0>(k, static_cast<int>(k), 0.0), "") << k;
  EXPECT_EQ(j.last(), 99 - 16);
  EXPECT_GT(j.skipped(), 0);
  ASSERT_EQ(j.put<1>(99, 0, 0.0), "");  // a restarted writer of stream 1
  EXPECT_EQ(j.next(), 99);
  EXPECT_EQ(j.get<0>(99), 99);
}

// --- PeerWatch ----------------------------------------------------------------------------------

msg::Heartbeat beat(const std::string& name, uint32_t pid, msg::ServiceState state = msg::RUNNING) {
  msg::Heartbeat h;
  h.name(name);
  h.pid(pid);
  h.host("here");
  h.state(state);
  return h;
}

struct Procs {
  std::set<uint32_t> dead;
  dds::PeerWatch::ProcessGone gone() {
    return [this](uint32_t pid) { return dead.count(pid) != 0; };
  }
};

TEST(PeerWatch, AHeartbeatFromAnotherProcessIsRejectedWhileTheFirstLives) {
  Procs procs;
  dds::PeerWatch w("here", 50ms, procs.gone());
  const auto t0 = dds::Clock::now();
  const dds::ParticipantId plant{1}, rogue{2};
  w.begin(t0);
  EXPECT_EQ(w.beat(beat("plant", 100), plant, t0), "");
  // A forgery naming the plant with a dead pid, from another participant: rejected and counted.
  procs.dead.insert(999);
  EXPECT_NE(w.beat(beat("plant", 999), rogue, t0 + 1ms), "");
  // The same pid from another participant: rejected too.
  EXPECT_NE(w.beat(beat("plant", 100), rogue, t0 + 2ms), "");
  EXPECT_EQ(w.rejected(), 2u);
  EXPECT_EQ(w.peer("plant")->last.pid(), 100u);
  EXPECT_EQ(w.check_source("plant", plant), "");
  EXPECT_NE(w.check_source("plant", rogue), "");
  EXPECT_EQ(w.check_source("detector", rogue), "");  // not seen yet: nothing to hold against it
  std::vector<dds::PeerWatch::Event> ev;
  w.watch({"plant"}, t0 + 10ms, true, ev);
  EXPECT_TRUE(ev.empty());
}

TEST(PeerWatch, ASilenceEveryoneSharesIsADeliveryStallUntilItLastsTooLong) {
  Procs procs;
  dds::PeerWatch w("here", 50ms, procs.gone());
  auto t = dds::Clock::now();
  std::vector<dds::PeerWatch::Event> ev;
  w.begin(t);
  ASSERT_EQ(w.beat(beat("detector", 1), dds::ParticipantId{1}, t), "");
  ASSERT_EQ(w.beat(beat("identifier", 2), dds::ParticipantId{2}, t), "");
  // Nobody heard for 1 s (the delivery to this watcher stalled), the watcher itself attentive.
  for (int i = 0; i < 100; ++i) {
    t += 10ms;
    w.begin(t);
    w.watch({"detector", "identifier"}, t, false, ev);
  }
  EXPECT_TRUE(ev.empty());
  // Beyond the limit it counts: both lost.
  for (int i = 0; i < 60; ++i) {
    t += 10ms;
    w.begin(t);
    w.watch({"detector", "identifier"}, t, false, ev);
  }
  EXPECT_EQ(ev.size(), 2u);
}

TEST(PeerWatch, LossRecoveryAndRestart) {
  Procs procs;
  dds::PeerWatch w("here", 50ms, procs.gone());
  auto t = dds::Clock::now();
  const dds::ParticipantId first{1}, second{2};
  std::vector<dds::PeerWatch::Event> ev;
  for (int i = 0; i < 5; ++i, t += 10ms) {
    w.begin(t);
    ASSERT_EQ(w.beat(beat("detector", 100), first, t), "");
    w.watch({"detector"}, t, true, ev);
  }
  EXPECT_TRUE(ev.empty());
  // Killed: the process table says so at the next check with pids.
  procs.dead.insert(100);
  w.begin(t);
  w.watch({"detector"}, t, false, ev);
  EXPECT_TRUE(ev.empty());
  w.watch({"detector"}, t, true, ev);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, dds::PeerWatch::Event::kLost);
  EXPECT_NE(ev[0].why.find("100 is gone"), std::string::npos) << ev[0].why;
  w.watch({"detector"}, t + 1s, true, ev);
  EXPECT_EQ(ev.size(), 1u);  // once
  // Started again: a new pid, a new participant, STARTING then RUNNING.
  ev.clear();
  t += 200ms;
  w.begin(t);
  EXPECT_EQ(w.beat(beat("detector", 200, msg::STARTING), second, t), "");
  w.take_events(ev);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, dds::PeerWatch::Event::kRestarted);
  ev.clear();
  EXPECT_EQ(w.beat(beat("detector", 200, msg::RUNNING), second, t + 5ms), "");
  w.take_events(ev);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, dds::PeerWatch::Event::kRecovered);
  EXPECT_EQ(w.check_source("detector", second), "");
  EXPECT_NE(w.check_source("detector", first), "");
}

TEST(PeerWatch, SilenceCountsOnlyWhileTheWatcherWasAttentive) {
  Procs procs;
  dds::PeerWatch w("here", 50ms, procs.gone());
  auto t = dds::Clock::now();
  std::vector<dds::PeerWatch::Event> ev;
  w.begin(t);
  ASSERT_EQ(w.beat(beat("identifier", 7), dds::ParticipantId{3}, t), "");
  // The watcher itself stalls for a second (a write blocked): not the identifier's silence.
  t += 1s;
  w.begin(t);
  w.watch({"identifier"}, t, true, ev);
  EXPECT_TRUE(ev.empty());
  // Attentive from then on, the plant heard every 10 ms: 60 ms without a heartbeat is a loss.
  for (int i = 0; i < 6; ++i) {
    t += 10ms;
    w.begin(t);
    ASSERT_EQ(w.beat(beat("controller", 9), dds::ParticipantId{5}, t), "");
    w.watch({"identifier"}, t, false, ev);
  }
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_NE(ev[0].why.find("silent for"), std::string::npos);
  // A peer that said it finished is not lost by falling silent.
  ASSERT_EQ(w.beat(beat("plant", 8, msg::FINISHED), dds::ParticipantId{4}, t), "");
  ev.clear();
  w.watch({"plant"}, t + 1s, true, ev);
  EXPECT_TRUE(ev.empty());
}

TEST(PeerWatch, ASampleOfItsStreamIsAPeersSignOfLifeOnlyFromItsParticipant) {
  Procs procs;
  dds::PeerWatch w("here", 50ms, procs.gone());
  auto t = dds::Clock::now();
  std::vector<dds::PeerWatch::Event> ev;
  const dds::ParticipantId detector{1}, rogue{9};
  w.begin(t);
  ASSERT_EQ(w.beat(beat("detector", 1), detector, t), "");
  const auto beat_at = t;
  // 300 ms with no heartbeat but a residual every millisecond: never lost, and what the
  // heartbeat said stays as of its time (refer_to_plant extrapolates from `seen`).
  for (int i = 0; i < 300; ++i) {
    t += 1ms;
    w.begin(t);
    ASSERT_EQ(w.heard_from("detector", detector, t), "");
    w.watch({"detector"}, t, false, ev);
  }
  EXPECT_TRUE(ev.empty());
  EXPECT_EQ(w.peer("detector")->seen, beat_at);
  EXPECT_EQ(w.peer("detector")->alive, t);
  // Samples from another participant are refused and keep no one alive: lost once more than 50 ms
  // have passed since the last true sample (the plant is heard meanwhile, so the silence is not one
  // every service shares).
  int lost_at = -1;
  for (int i = 1; i <= 60; ++i) {
    t += 1ms;
    w.begin(t);
    EXPECT_NE(w.heard_from("detector", rogue, t), "");
    ASSERT_EQ(w.beat(beat("plant", 2), dds::ParticipantId{2}, t), "");
    w.watch({"detector"}, t, false, ev);
    if (lost_at < 0 && !ev.empty()) lost_at = i;
  }
  EXPECT_EQ(lost_at, 51);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].name, "detector");
  // A stream sample of a service not seen yet binds nothing and is not refused.
  EXPECT_EQ(w.heard_from("identifier", rogue, t), "");
  EXPECT_EQ(w.peer("identifier"), nullptr);
}

TEST(HeartbeatSchedule, SlowerWhileTheStreamFlowsAndBackToThePeriodOnceItStops) {
  const dds::Clock::time_point t0{std::chrono::seconds(100)};
  // A service's loop, 1 ms a turn, as HealthWriter::tick is driven: it streams a sample every
  // turn for 300 ms and then stops; the times its heartbeats go.
  std::vector<int> beats;  // ms after t0
  dds::Clock::time_point last_beat{}, last_sample{};
  for (int ms = 0; ms <= 340; ++ms) {
    const auto now = t0 + std::chrono::milliseconds(ms);
    if (ms > 0 && ms <= 300) last_sample = now;  // the sample is written before the tick
    if (now >= dds::next_heartbeat(last_beat, last_sample, 10ms, 100ms)) {
      beats.push_back(ms);
      last_beat = now;
    }
  }
  // The first at once, then every 100 ms while the stream flows, then every 10 ms from a period
  // after its last sample.
  EXPECT_EQ(beats, (std::vector<int>{0, 100, 200, 300, 310, 320, 330, 340}));
  // No stream: every period. A streaming period below the period means the period.
  EXPECT_EQ(dds::next_heartbeat(t0, {}, 10ms, 100ms), t0 + 10ms);
  EXPECT_EQ(dds::next_heartbeat(t0, t0 + 5ms, 10ms, 1ms), t0 + 10ms);
  // The stream stopped 30 ms after the last heartbeat: the next one 10 ms after its last sample.
  EXPECT_EQ(dds::next_heartbeat(t0, t0 + 30ms, 10ms, 100ms), t0 + 40ms);
}

// --- the estimators' gap and brake rules, the supervisor's losses --------------------------------

SystemParams defaults() { return ConfigBuilder().build(); }

// A fault-free run's samples, from the simulation itself.
std::vector<JointSample> samples(const SystemParams& p, int n) {
  Simulation sim(p);
  std::vector<JointSample> out;
  sim.run([&](const StepView& v) {
    if (static_cast<int>(out.size()) < n) out.push_back(v.sample);
  });
  return out;
}

TEST(DetectorRules, AGapRestartsTheFilterInsteadOfRaisingAFalseAlarm) {
  SystemParams p = defaults();
  p.steps = 3000;
  const auto s = samples(p, 3000);
  auto model = make_estimator_model(p);
  Detector d(*model, p.detector);
  for (int k = 0; k < 1000; ++k) ASSERT_FALSE(d.step(s[k]).new_detection[0] || d.result().new_detection[1]);
  // 500 steps missing (a stalled reader): fed on from step 1500.
  double peak = 0;
  for (int k = 1500; k < 3000; ++k) {
    const auto& r = d.step(s[k]);
    ASSERT_FALSE(r.detected[0] || r.detected[1]) << "false alarm at step " << k;
    peak = std::max(peak, r.eps.cwiseAbs().maxCoeff());
  }
  EXPECT_EQ(d.gaps(), 1);
  EXPECT_LT(peak, p.detector.mu.minCoeff());
  // Without the restart (the samples renumbered as if contiguous), the same jump is a residual
  // far above the threshold: the rule is what prevents the alarm.
  Detector naive(*model, p.detector);
  double naive_peak = 0;
  for (int k = 0; k < 1000; ++k) naive.step(s[k]);
  for (int k = 1500; k < 1600; ++k) {
    JointSample x = s[k];
    x.k = k - 500;
    naive_peak = std::max(naive_peak, naive.step(x).eps.cwiseAbs().maxCoeff());
  }
  EXPECT_GT(naive_peak, p.detector.mu.maxCoeff());
}

TEST(DetectorRules, ABrakedJointIsNotDetected) {
  SystemParams p = defaults();
  p.steps = 2000;
  auto s = samples(p, 2000);
  auto model = make_estimator_model(p);
  Detector d(*model, p.detector);
  // From step 500 joint 1's measured torque is off by 20 N*m (D[eps] -> 20 alpha/beta, over mu) (what an unmodelled brake looks like).
  bool detected_while_braked = false;
  for (int k = 0; k < 1000; ++k) {
    JointSample x = s[k];
    if (k >= 500) {
      x.tau_applied[0] += 20.0;
      x.braked[0] = true;
    }
    detected_while_braked |= d.step(x).detected[0];
  }
  EXPECT_FALSE(detected_while_braked);
  // The same offset without the brake signal is detected at once.
  Detector plain(*model, p.detector);
  int64_t at = -1;
  for (int k = 0; k < 1000 && at < 0; ++k) {
    JointSample x = s[k];
    if (k >= 500) x.tau_applied[0] += 20.0;
    if (plain.step(x).new_detection[0]) at = k;
  }
  EXPECT_GE(at, 500);
  EXPECT_LT(at, 520);
}

TEST(IdentifierRules, StartsAtTheFirstDetectionAndAgainAfterAGap) {
  SystemParams p = defaults();
  p.steps = 1200;
  const auto s = samples(p, 1200);
  auto model = make_estimator_model(p);
  IdentifierStage stage(*model, p.identifier, /*always_on=*/false);
  DetectorResult none;
  none.eps = none.dead_zone = Vec::Zero(2);
  for (int k = 0; k < 100; ++k) EXPECT_FALSE(stage.step(s[k], none).active);
  DetectorResult hit = none;
  hit.new_detection[1] = hit.detected[1] = true;
  EXPECT_TRUE(stage.step(s[100], hit).active);
  EXPECT_TRUE(stage.started_now());
  DetectorResult latched = none;
  latched.detected[1] = true;
  EXPECT_FALSE((stage.step(s[101], latched), stage.started_now()));
  EXPECT_TRUE(stage.step(s[900], latched).active);  // 798 steps missing
  EXPECT_TRUE(stage.started_now());
  EXPECT_EQ(stage.gaps(), 1);
}

TEST(SupervisorRules, ALostServiceStopsTheArmInEveryModeTheRecorderOnlyWarns) {
  for (bool apply : {false, true}) {
    SystemParams p = defaults();
    p.supervisor.apply_responses = apply;
    auto model = make_estimator_model(p);
    Supervisor sup(*model, p.supervisor);
    const SupervisorStep& a = sup.service_lost("recorder", "its process 5 is gone", 100, 0.1);
    EXPECT_FALSE(a.command.has_value());
    ASSERT_EQ(sup.alerts().size(), 1u);
    EXPECT_EQ(sup.alerts()[0].severity, Severity::kWarning);
    const SupervisorStep& b = sup.service_lost("detector", "no heartbeat for 60 ms", 120, 0.12);
    ASSERT_TRUE(b.command.has_value()) << "apply_responses " << apply;
    EXPECT_TRUE(b.command->stop);
    EXPECT_EQ(b.command->joint[0], JointAction::kBrake);
    EXPECT_EQ(b.command->joint[1], JointAction::kBrake);
    EXPECT_EQ(b.command->apply_step, 120 + p.supervisor.latency_steps);
    EXPECT_EQ(sup.alerts().back().severity, Severity::kCritical);
    EXPECT_TRUE(sup.alerts().back().applied);
    const SupervisorStep& c = sup.service_recovered("detector", "pid 9", 300, 0.3);
    EXPECT_FALSE(c.command.has_value());
    EXPECT_EQ(sup.alerts().back().severity, Severity::kInfo);
    EXPECT_NE(sup.alerts().back().text.find("stays stopped"), std::string::npos);
  }
}

}  // namespace
}  // namespace rfdi
