// The translators between the IDL types and the core's structs, without DDS: a round trip is
// exact, every enum value maps both ways by name, and what a wrong peer could send is rejected
// with a reason naming the field.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/dds/names.h"
#include "common/dds/translate.h"

namespace rfdi::dds {
namespace {

constexpr WireBounds kBounds{2, 60000};  // two joints, 60 s at 1 kHz

// Filled in place: copying a fixed-capacity Vec whose unused capacity is uninitialized draws a
// (harmless) -Wuninitialized from g++.
void sample(JointSample& s) {
  s.k = 1234;
  s.t = 1.234;
  s.q.resize(2);
  s.q << 0.1, -0.2;
  s.dq.resize(2);
  s.dq << 1.0 / 3.0, std::nextafter(0.5, 1.0);
  s.tau_applied.resize(2);
  s.tau_applied << -3.25, 1e-300;
  s.braked = {};
  s.braked[1] = true;
}

// --- enums ----------------------------------------------------------------------------------

// Every enumerator of the IDL against its core value, by name: the independent truth is this
// table, written from idl/rfdi.idl and the core's headers.
template <typename C, typename W>
void expect_enum(const std::vector<std::pair<C, W>>& table, uint32_t wire_count, const char* what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(table.size(), wire_count) << "the table must list every enumerator of the IDL";
  for (const auto& [c, w] : table) {
    EXPECT_EQ(to_wire(c), w) << "core value " << static_cast<int>(c);
    C back{};
    ASSERT_TRUE(from_wire(w, back)) << "wire value " << static_cast<uint32_t>(w);
    EXPECT_EQ(back, c);
  }
  // Out of range, just past the end and far beyond: rejected, the output untouched.
  for (uint32_t v : {wire_count, wire_count + 1, 255u, 65536u, std::numeric_limits<uint32_t>::max()}) {
    C out = table.back().first;
    EXPECT_FALSE(from_wire(static_cast<W>(v), out)) << "wire value " << v;
    EXPECT_EQ(out, table.back().first);
  }
}

TEST(TranslateEnums, EveryValueMapsBothWaysAndOutOfRangeIsRejected) {
  expect_enum<ControlMode, msg::ControlMode>({{ControlMode::kTracking, msg::TRACKING},
                                              {ControlMode::kDerated, msg::DERATED},
                                              {ControlMode::kStopping, msg::STOPPING},
                                              {ControlMode::kHolding, msg::HOLDING}},
                                             4, "ControlMode");
  expect_enum<JointAction, msg::JointAction>({{JointAction::kTrack, msg::TRACK},
                                              {JointAction::kCut, msg::CUT},
                                              {JointAction::kBrake, msg::BRAKE},
                                              {JointAction::kCutBrake, msg::CUT_BRAKE},
                                              {JointAction::kProbe, msg::PROBE}},
                                             5, "JointAction");
  expect_enum<FaultClass, msg::FaultClass>({{FaultClass::kNone, msg::NO_FAULT},
                                            {FaultClass::kFreeSwinging, msg::FREE_SWINGING},
                                            {FaultClass::kLocked, msg::LOCKED},
                                            {FaultClass::kRamp, msg::RAMP},
                                            {FaultClass::kSaturated, msg::SATURATED},
                                            {FaultClass::kUnknown, msg::UNKNOWN},
                                            {FaultClass::kUndetermined, msg::UNDETERMINED}},
                                           msg::FAULT_CLASS_COUNT, "FaultClass");
  expect_enum<FaultType, msg::FaultType>({{FaultType::kFreeSwinging, msg::FREE_SWINGING_FAULT},
                                          {FaultType::kLocked, msg::LOCKED_FAULT},
                                          {FaultType::kRamp, msg::RAMP_FAULT},
                                          {FaultType::kSaturated, msg::SATURATED_FAULT}},
                                         4, "FaultType");
  expect_enum<Severity, msg::Severity>({{Severity::kInfo, msg::INFO},
                                        {Severity::kWarning, msg::WARNING},
                                        {Severity::kCritical, msg::CRITICAL}},
                                       3, "Severity");
  expect_enum<Action, msg::ResponseAction>({{Action::kNone, msg::NO_ACTION},
                                            {Action::kBrakeHold, msg::BRAKE_HOLD},
                                            {Action::kCutBrakeStop, msg::CUT_BRAKE_STOP},
                                            {Action::kDerate, msg::DERATE},
                                            {Action::kContinueHealthy, msg::CONTINUE_HEALTHY},
                                            {Action::kControlledStop, msg::CONTROLLED_STOP},
                                            {Action::kSafeStop, msg::SAFE_STOP},
                                            {Action::kReleaseWatch, msg::RELEASE_WATCH},
                                            {Action::kReleaseProbe, msg::RELEASE_PROBE}},
                                           9, "ResponseAction");
  expect_enum<IdentifierMethod, msg::IdentifierMethod>(
      {{IdentifierMethod::kSeedObserver, msg::SEED_OBSERVER},
       {IdentifierMethod::kMomentumObserver, msg::MOMENTUM_OBSERVER}},
      2, "IdentifierMethod");
  for (msg::ServiceState s : {msg::STARTING, msg::READY, msg::RUNNING, msg::FINISHED,
                              msg::SHUTTING_DOWN, msg::FAILED}) {
    EXPECT_TRUE(known(s)) << s;
  }
  for (uint32_t v : {6u, 7u, std::numeric_limits<uint32_t>::max()}) {
    EXPECT_FALSE(known(static_cast<msg::ServiceState>(v))) << v;
  }
}

// --- strings --------------------------------------------------------------------------------

TEST(TranslateStrings, Utf8IsValidatedAsRfc3629Says) {
  EXPECT_TRUE(valid_utf8(""));
  EXPECT_TRUE(valid_utf8("joint 2: free_swinging"));
  EXPECT_TRUE(valid_utf8("\xCE\xB6\xCC\x82 \xE2\x89\xA5 \xC2\xB5"));  // ζ̂ ≥ µ
  EXPECT_TRUE(valid_utf8("\xF0\x9F\xA4\x96"));                         // U+1F916
  EXPECT_TRUE(valid_utf8("\xF4\x8F\xBF\xBF"));                         // U+10FFFF
  EXPECT_TRUE(valid_utf8("\xED\x9F\xBF"));                             // U+D7FF
  EXPECT_FALSE(valid_utf8("\x80"));                  // a continuation byte first
  EXPECT_FALSE(valid_utf8("\xC3"));                  // cut short
  EXPECT_FALSE(valid_utf8("\xE2\x89"));              // cut short
  EXPECT_FALSE(valid_utf8("\xC0\xAF"));              // overlong '/'
  EXPECT_FALSE(valid_utf8("\xC1\xBF"));              // overlong
  EXPECT_FALSE(valid_utf8("\xE0\x80\xAF"));          // overlong
  EXPECT_FALSE(valid_utf8("\xF0\x80\x80\xAF"));      // overlong
  EXPECT_FALSE(valid_utf8("\xED\xA0\x80"));          // surrogate U+D800
  EXPECT_FALSE(valid_utf8("\xF4\x90\x80\x80"));      // above U+10FFFF
  EXPECT_FALSE(valid_utf8("\xF5\x80\x80\x80"));
  EXPECT_FALSE(valid_utf8("\xFF"));
  EXPECT_FALSE(valid_utf8("ok \xC3\x28 then"));      // a second byte that is not a continuation
}

TEST(TranslateStrings, FitCutsAtACharacterBoundary) {
  EXPECT_EQ(fit("abc", 3), "abc");
  EXPECT_EQ(fit("abcd", 3), "abc");
  // "a" then U+03B6 (2 bytes) then U+2265 (3 bytes).
  const std::string s = "a\xCE\xB6\xE2\x89\xA5";
  EXPECT_EQ(fit(s, 6), s);
  EXPECT_EQ(fit(s, 5), "a\xCE\xB6");
  EXPECT_EQ(fit(s, 4), "a\xCE\xB6");
  EXPECT_EQ(fit(s, 3), "a\xCE\xB6");
  EXPECT_EQ(fit(s, 2), "a");
  EXPECT_EQ(fit(s, 0), "");
  // An alert text of 300 two-byte characters goes on the wire as 127 of them and is accepted.
  std::string longer;
  for (int i = 0; i < 300; ++i) longer += "\xCE\xB6";
  AlertEvent e;
  e.alert.id = 1;
  e.alert.text = longer;
  e.source = service::kSupervisor;
  msg::Alert m;
  to_msg(e, m);
  EXPECT_EQ(m.text().size(), 254u);
  AlertEvent back;
  EXPECT_EQ(from_msg(m, kBounds, back), "");
}

// --- rfdi/plant/state -----------------------------------------------------------------------

TEST(Translate, JointStateRoundTripIsExact) {
  JointSample s;
  sample(s);
  msg::JointState m;
  to_msg(s, m);
  JointSample back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.k, s.k);
  EXPECT_EQ(back.t, s.t);
  EXPECT_EQ(back.q, s.q);
  EXPECT_EQ(back.dq, s.dq);  // bit for bit: lockstep equals sim through this
  EXPECT_EQ(back.tau_applied, s.tau_applied);
  EXPECT_EQ(back.braked, s.braked);
  EXPECT_EQ(m.braked(), (std::vector<bool>{false, true}));
}

TEST(Translate, JointStateBadFieldsAreRejectedWithTheirNames) {
  JointSample s;
  sample(s);
  msg::JointState m;
  JointSample back;
  to_msg(s, m);
  m.q({0.1, 0.2, 0.3});
  EXPECT_EQ(from_msg(m, kBounds, back), "q: 3 values, expected 2 (one per joint)");
  to_msg(s, m);
  m.dq()[1] = NAN;
  EXPECT_EQ(from_msg(m, kBounds, back), "dq[2] is not finite");
  to_msg(s, m);
  m.tau_applied()[0] = -INFINITY;
  EXPECT_EQ(from_msg(m, kBounds, back), "tau_applied[1] is not finite");
  to_msg(s, m);
  m.braked({true});
  EXPECT_EQ(from_msg(m, kBounds, back), "braked: 1 values, expected 2");
  to_msg(s, m);
  m.t(INFINITY);
  EXPECT_EQ(from_msg(m, kBounds, back), "t is not finite");
  to_msg(s, m);
  m.k(-5);
  EXPECT_EQ(from_msg(m, kBounds, back), "k: step -5 outside the run's steps 0..59999");
  m.k(60000);
  EXPECT_EQ(from_msg(m, kBounds, back), "k: step 60000 outside the run's steps 0..59999");
  m.k(59999);
  EXPECT_EQ(from_msg(m, kBounds, back), "");
  // The transitional overload: the joint count alone, any step >= 0.
  m.k(std::numeric_limits<int64_t>::max() - 1);
  EXPECT_EQ(from_msg(m, 2, back), "");
  m.k(-1);
  EXPECT_EQ(from_msg(m, 2, back), "k: step -1 is negative");
  // Bounds the core's vectors cannot hold.
  EXPECT_EQ(from_msg(m, WireBounds{8, 10}, back), "bounds: 8 joints, expected 1..7");
  EXPECT_EQ(from_msg(m, WireBounds{0, 10}, back), "bounds: 0 joints, expected 1..7");
}

// --- rfdi/plant/truth -----------------------------------------------------------------------

TEST(Translate, PlantTruthRoundTripsAndIsChecked) {
  PlantTruth s;
  s.k = 7;
  s.t = 0.007;
  s.q = Vec::Constant(2, 0.5);
  s.dq = Vec::Constant(2, -0.25);
  s.ddq = Vec::Constant(2, 3.0);
  s.zeta = Vec::Constant(2, 0.125);
  s.zeta_bar = Vec::Constant(2, 1.5);
  s.brake_torque = Vec::Constant(2, 0.0);
  s.fault_active[1] = true;
  s.held[0] = true;
  msg::PlantTruth m;
  to_msg(s, m);
  PlantTruth back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.k, 7);
  EXPECT_EQ(back.ddq, s.ddq);
  EXPECT_EQ(back.zeta_bar, s.zeta_bar);
  EXPECT_EQ(back.fault_active, s.fault_active);
  EXPECT_EQ(back.held, s.held);
  m.zeta_bar()[0] = NAN;
  EXPECT_EQ(from_msg(m, kBounds, back), "zeta_bar[1] is not finite");
  to_msg(s, m);
  m.held({true, false, false});
  EXPECT_EQ(from_msg(m, kBounds, back), "held: 3 values, expected 2");
  to_msg(s, m);
  m.brake_torque({});
  EXPECT_EQ(from_msg(m, kBounds, back), "brake_torque: 0 values, expected 2 (one per joint)");
  to_msg(s, m);
  m.k(60000);
  EXPECT_EQ(from_msg(m, kBounds, back), "k: step 60000 outside the run's steps 0..59999");
}

// --- rfdi/control/torque --------------------------------------------------------------------

void torque(TorqueStep& t) {
  t.cmd.k = 9;
  t.cmd.tau = Vec::Constant(2, 1.5);
  t.cmd.brake = {};
  t.cmd.brake[0] = true;
  t.cmd.power_off = {};
  t.cmd.power_off[1] = true;
  t.cmd.mode = ControlMode::kStopping;
  t.cmd.time_scale = 0.25;
  t.q_ref = Vec::Constant(2, 0.3);
  t.in_force = AccommodationCommand{};
  t.in_force.joint[0] = JointAction::kCutBrake;
  t.in_force.joint[1] = JointAction::kCut;
  t.in_force.stop = true;
}

TEST(Translate, TorqueCommandCarriesTheAccommodationInForce) {
  TorqueStep t;
  torque(t);
  msg::TorqueCommand m;
  to_msg(t, m);
  TorqueStep back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.cmd.k, 9);
  EXPECT_EQ(back.cmd.tau, t.cmd.tau);
  EXPECT_TRUE(back.cmd.brake[0]);
  EXPECT_FALSE(back.cmd.brake[1]);
  EXPECT_TRUE(back.cmd.power_off[1]);
  EXPECT_EQ(back.cmd.mode, ControlMode::kStopping);
  EXPECT_EQ(back.cmd.time_scale, 0.25);
  EXPECT_EQ(back.q_ref, t.q_ref);
  EXPECT_EQ(back.in_force.joint[0], JointAction::kCutBrake);
  EXPECT_EQ(back.in_force.joint[1], JointAction::kCut);
  EXPECT_TRUE(back.in_force.stop);
  // A stopped trajectory's time scale is 0: accepted.
  m.time_scale(0.0);
  EXPECT_EQ(from_msg(m, kBounds, back), "");
}

TEST(Translate, TorqueCommandBadFieldsAreRejectedWithTheirNames) {
  TorqueStep t;
  torque(t);
  msg::TorqueCommand m;
  TorqueStep back;
  to_msg(t, m);
  m.brake({true});
  EXPECT_EQ(from_msg(m, kBounds, back), "brake: 1 values, expected 2");
  to_msg(t, m);
  m.power_off({true, true, true});
  EXPECT_EQ(from_msg(m, kBounds, back), "power_off: 3 values, expected 2");
  to_msg(t, m);
  m.tau()[1] = NAN;
  EXPECT_EQ(from_msg(m, kBounds, back), "tau[2] is not finite");
  to_msg(t, m);
  m.q_ref({0.0});
  EXPECT_EQ(from_msg(m, kBounds, back), "q_ref: 1 values, expected 2 (one per joint)");
  to_msg(t, m);
  m.mode(static_cast<msg::ControlMode>(4));
  EXPECT_EQ(from_msg(m, kBounds, back), "mode 4 unknown");
  to_msg(t, m);
  m.time_scale(1.5);
  EXPECT_EQ(from_msg(m, kBounds, back), "time_scale 1.500000 outside [0.000000, 1.000000]");
  m.time_scale(NAN);
  EXPECT_EQ(from_msg(m, kBounds, back), "time_scale nan outside [0.000000, 1.000000]");
  to_msg(t, m);
  m.actions()[1] = static_cast<msg::JointAction>(17);
  EXPECT_EQ(from_msg(m, kBounds, back), "actions[2] 17 unknown");
  to_msg(t, m);
  m.actions().pop_back();
  EXPECT_EQ(from_msg(m, kBounds, back), "actions: 1 values, expected 2");
  to_msg(t, m);
  m.k(-1);
  EXPECT_EQ(from_msg(m, kBounds, back), "k: step -1 outside the run's steps 0..59999");
}

// --- rfdi/detector/residual -----------------------------------------------------------------

TEST(Translate, ResidualRoundTripsAndIsChecked) {
  DetectorResult r;
  r.k = 40000;
  r.eps = Vec::Constant(2, 0.01);
  r.dead_zone = Vec::Constant(2, 0.0);
  r.dead_zone[1] = 0.2;
  r.detected[1] = true;
  r.new_detection[1] = true;
  Vec mu(2);
  mu << 0.0375, 0.0132;
  msg::Residual m;
  to_msg(r, mu, m);
  EXPECT_EQ(m.mu(), (std::vector<double>{0.0375, 0.0132}));
  DetectorResult back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.k, 40000);
  EXPECT_EQ(back.eps, r.eps);
  EXPECT_EQ(back.dead_zone, r.dead_zone);
  EXPECT_EQ(back.detected, r.detected);
  EXPECT_EQ(back.new_detection, r.new_detection);
  m.mu()[0] = INFINITY;
  EXPECT_EQ(from_msg(m, kBounds, back), "mu[1] is not finite");
  to_msg(r, mu, m);
  m.new_detection({});
  EXPECT_EQ(from_msg(m, kBounds, back), "new_detection: 0 values, expected 2");
  to_msg(r, mu, m);
  m.eps({1, 2, 3, 4, 5, 6, 7, 8});
  EXPECT_EQ(from_msg(m, kBounds, back), "eps: 8 values, expected 2 (one per joint)");
}

// --- rfdi/detector/detection ----------------------------------------------------------------

TEST(Translate, FaultDetectionRoundTripsAndIsChecked) {
  DetectionEvent e;
  e.joint = 1;
  e.k = 40123;
  e.t = 40.123;
  e.dead_zone = 0.05;
  e.mu = 0.0132;
  msg::FaultDetection m;
  to_msg(e, m);
  EXPECT_EQ(m.joint(), 2);
  DetectionEvent back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.joint, 1);
  EXPECT_EQ(back.k, 40123);
  EXPECT_EQ(back.t, 40.123);
  EXPECT_EQ(back.dead_zone, 0.05);
  EXPECT_EQ(back.mu, 0.0132);
  m.joint(0);
  EXPECT_EQ(from_msg(m, kBounds, back), "joint 0 outside 1..2");
  m.joint(3);
  EXPECT_EQ(from_msg(m, kBounds, back), "joint 3 outside 1..2");
  to_msg(e, m);
  m.k(60000);
  EXPECT_EQ(from_msg(m, kBounds, back), "k: step 60000 outside the run's steps 0..59999");
  to_msg(e, m);
  m.t(NAN);
  EXPECT_EQ(from_msg(m, kBounds, back), "t is not finite");
  to_msg(e, m);
  m.dead_zone(INFINITY);
  EXPECT_EQ(from_msg(m, kBounds, back), "dead_zone is not finite");
  to_msg(e, m);
  m.mu(NAN);
  EXPECT_EQ(from_msg(m, kBounds, back), "mu is not finite");
}

// --- rfdi/identifier/signature --------------------------------------------------------------

TEST(Translate, FaultSignatureRoundTripsAndIsChecked) {
  Signature s;
  s.k = 3;
  s.active = true;
  s.zeta_hat = Vec::Constant(2, 0.5);
  s.zeta_tau = Vec::Constant(2, 0.25);
  s.e = Vec::Constant(2, -1e-6);
  msg::FaultSignature m;
  to_msg(s, IdentifierMethod::kMomentumObserver, m);
  Signature back;
  IdentifierMethod method = IdentifierMethod::kSeedObserver;
  ASSERT_EQ(from_msg(m, kBounds, back, method), "");
  EXPECT_EQ(method, IdentifierMethod::kMomentumObserver);
  EXPECT_TRUE(back.active);
  EXPECT_EQ(back.zeta_hat, s.zeta_hat);
  EXPECT_EQ(back.zeta_tau, s.zeta_tau);
  EXPECT_EQ(back.e, s.e);
  m.method(static_cast<msg::IdentifierMethod>(2));
  EXPECT_EQ(from_msg(m, kBounds, back, method), "method 2 unknown");
  to_msg(s, IdentifierMethod::kSeedObserver, m);
  m.zeta_tau()[1] = NAN;
  EXPECT_EQ(from_msg(m, kBounds, back, method), "zeta_tau[2] is not finite");
  to_msg(s, IdentifierMethod::kSeedObserver, m);
  m.e({0.0});
  EXPECT_EQ(from_msg(m, kBounds, back, method), "e: 1 values, expected 2 (one per joint)");
  to_msg(s, IdentifierMethod::kSeedObserver, m);
  m.k(-2);
  EXPECT_EQ(from_msg(m, kBounds, back, method), "k: step -2 outside the run's steps 0..59999");
}

// --- rfdi/supervisor/diagnosis --------------------------------------------------------------

void diagnosis(Diagnosis& d) {
  d.joint = 0;
  d.cls = FaultClass::kRamp;
  d.k = 30500;
  d.t = 30.5;
  d.fit = ClassFit{};
  d.fit.cls = FaultClass::kRamp;
  d.fit.confidence = 0.97;
  d.fit.slope = 0.048;
  d.fit.ramp_start = 30.01;
  d.fit.window_s = 0.4;
  d.fit.t_stat = NAN;  // evidence may be NaN
  d.fit.candidates[static_cast<int>(FaultClass::kRamp)] = 0.97;
  d.fit.candidates[static_cast<int>(FaultClass::kFreeSwinging)] = 0.03;
}

TEST(Translate, FaultDiagnosisRoundTripsAndIsChecked) {
  Diagnosis d;
  diagnosis(d);
  msg::FaultDiagnosis m;
  to_msg(d, 4, m);
  EXPECT_EQ(m.index(), 4u);
  EXPECT_TRUE(m.committed());
  Diagnosis back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.joint, 0);
  EXPECT_EQ(back.cls, FaultClass::kRamp);
  EXPECT_EQ(back.k, 30500);
  EXPECT_EQ(back.fit.slope, 0.048);
  EXPECT_EQ(back.fit.ramp_start, 30.01);
  EXPECT_EQ(back.fit.candidates, d.fit.candidates);
  EXPECT_TRUE(std::isnan(back.fit.t_stat));

  to_msg(d, kMaxEvents - 1, m);
  EXPECT_EQ(from_msg(m, kBounds, back), "");
  // An index at the wire's limit would wrap a reader's index + 1.
  to_msg(d, std::numeric_limits<uint32_t>::max(), m);
  EXPECT_EQ(from_msg(m, kBounds, back), "index 4294967295 outside 0..99999");
  to_msg(d, kMaxEvents, m);
  EXPECT_EQ(from_msg(m, kBounds, back), "index 100000 outside 0..99999");
  to_msg(d, 4, m);
  m.cls(static_cast<msg::FaultClass>(7));
  EXPECT_EQ(from_msg(m, kBounds, back), "cls 7 unknown");
  to_msg(d, 4, m);
  m.joint(3);
  EXPECT_EQ(from_msg(m, kBounds, back), "joint 3 outside 1..2");
  to_msg(d, 4, m);
  m.candidates().pop_back();
  EXPECT_EQ(from_msg(m, kBounds, back), "candidates: 6 values, expected 7");
  to_msg(d, 4, m);
  m.candidates()[2] = 1.5;
  EXPECT_EQ(from_msg(m, kBounds, back), "candidates[2]: probability 1.500000 outside [0, 1]");
  to_msg(d, 4, m);
  m.confidence(-0.1);
  EXPECT_EQ(from_msg(m, kBounds, back), "confidence -0.100000 outside [0.000000, 1.000000]");
  to_msg(d, 4, m);
  m.k(70000);
  EXPECT_EQ(from_msg(m, kBounds, back), "k: step 70000 outside the run's steps 0..59999");
  to_msg(d, 4, m);
  m.t(NAN);
  EXPECT_EQ(from_msg(m, kBounds, back), "t is not finite");
  to_msg(d, 4, m);
  m.slope(NAN);
  EXPECT_EQ(from_msg(m, kBounds, back), "slope is not finite");
  to_msg(d, 4, m);
  m.committed(false);
  EXPECT_EQ(from_msg(m, kBounds, back), "committed: false for class ramp");
  d.cls = FaultClass::kUndetermined;
  to_msg(d, 4, m);
  EXPECT_FALSE(m.committed());
  EXPECT_EQ(from_msg(m, kBounds, back), "");
  m.committed(true);
  EXPECT_EQ(from_msg(m, kBounds, back), "committed: true for class undetermined");
  d.cls = FaultClass::kSaturated;
  d.fit.tau_max = INFINITY;
  to_msg(d, 4, m);
  EXPECT_EQ(from_msg(m, kBounds, back), "tau_max is not finite");
}

// --- rfdi/supervisor/accommodation ----------------------------------------------------------

void accommodation(AccommodationEvent& e) {
  e.seq = 2;
  e.decided_step = 100;
  e.cmd = AccommodationCommand{};
  e.cmd.apply_step = 102;
  e.cmd.joint[0] = JointAction::kProbe;
  e.cmd.probe_torque[0] = -2.25;
  e.cmd.joint[1] = JointAction::kBrake;
  e.cmd.time_scale = 0.5;
  e.cmd.stop = true;
  e.reason = "joint 2: free_swinging";
}

TEST(Translate, AccommodationCommandRoundTripsAndIsChecked) {
  AccommodationEvent e;
  accommodation(e);
  msg::AccommodationCommand m;
  to_msg(e, 2, m);
  AccommodationEvent back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.seq, 2u);
  EXPECT_EQ(back.decided_step, 100);
  EXPECT_EQ(back.cmd.joint[0], JointAction::kProbe);
  EXPECT_EQ(back.cmd.probe_torque[0], -2.25);
  EXPECT_EQ(back.cmd.joint[1], JointAction::kBrake);
  EXPECT_EQ(back.cmd.probe_torque[1], 0.0);
  EXPECT_EQ(back.cmd.apply_step, 102);
  EXPECT_EQ(back.cmd.time_scale, 0.5);
  EXPECT_TRUE(back.cmd.stop);
  EXPECT_EQ(back.reason, e.reason);

  m.time_scale(1.5);
  EXPECT_EQ(from_msg(m, kBounds, back), "time_scale 1.500000 outside (0, 1]");
  m.time_scale(0.0);
  EXPECT_EQ(from_msg(m, kBounds, back), "time_scale 0.000000 outside (0, 1]");
  to_msg(e, 2, m);
  m.seq(0);
  EXPECT_EQ(from_msg(m, kBounds, back), "seq 0 outside 1..100000 (commands count from 1)");
  m.seq(kMaxEvents);
  EXPECT_EQ(from_msg(m, kBounds, back), "");
  m.seq(kMaxEvents + 1);
  EXPECT_EQ(from_msg(m, kBounds, back), "seq 100001 outside 1..100000 (commands count from 1)");
  to_msg(e, 2, m);
  m.joint().push_back(msg::TRACK);
  EXPECT_EQ(from_msg(m, kBounds, back), "joint: 3 actions, expected 2");
  to_msg(e, 2, m);
  m.joint()[1] = static_cast<msg::JointAction>(5);
  EXPECT_EQ(from_msg(m, kBounds, back), "joint[2] 5 unknown");
  // The probe torque: one per joint, finite, and only where the joint is probed.
  to_msg(e, 2, m);
  m.probe_torque()[0] = NAN;
  EXPECT_EQ(from_msg(m, kBounds, back), "probe_torque[1] is not finite");
  to_msg(e, 2, m);
  m.probe_torque().pop_back();
  EXPECT_EQ(from_msg(m, kBounds, back), "probe_torque: 1 values, expected 2 (one per joint)");
  to_msg(e, 2, m);
  m.probe_torque()[1] = 1.0;
  EXPECT_EQ(from_msg(m, kBounds, back), "probe_torque[2] 1.000000 for a joint that is not probed");
  to_msg(e, 2, m);
  m.decided_step(60000);
  EXPECT_EQ(from_msg(m, kBounds, back), "decided_step: step 60000 outside the run's steps 0..59999");
  to_msg(e, 2, m);
  m.apply_step(99);
  EXPECT_EQ(from_msg(m, kBounds, back), "apply_step 99 not within 1000000 steps after step 100");
  m.apply_step(100 + kMaxLatencySteps + 1);
  EXPECT_EQ(from_msg(m, kBounds, back), "apply_step 1000101 not within 1000000 steps after step 100");
  // Extremes whose difference overflows an int64 (found by tests/fuzz/wire.cc).
  m.decided_step(std::numeric_limits<int64_t>::min() + 1234);
  m.apply_step(1236);
  EXPECT_EQ(from_msg(m, kBounds, back),
            "decided_step: step -9223372036854774574 outside the run's steps 0..59999");
  m.decided_step(100);
  m.apply_step(std::numeric_limits<int64_t>::max());
  EXPECT_EQ(from_msg(m, kBounds, back),
            "apply_step 9223372036854775807 not within 1000000 steps after step 100");
  // In force after the run's last step (decided near its end): accepted.
  m.apply_step(60001);
  m.decided_step(59999);
  EXPECT_EQ(from_msg(m, kBounds, back), "");
  to_msg(e, 2, m);
  m.reason("brake \xC3");
  EXPECT_EQ(from_msg(m, kBounds, back), "reason is not valid UTF-8");
}

// --- rfdi/supervisor/status -----------------------------------------------------------------

TEST(Translate, SupervisorStatusRoundTripsAndIsChecked) {
  SupervisorProgress p{59999, 3, 2, kMaxEvents};
  msg::SupervisorStatus m;
  to_msg(p, m);
  SupervisorProgress back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.k, 59999);
  EXPECT_EQ(back.diagnoses, 3u);
  EXPECT_EQ(back.alerts, 2u);
  EXPECT_EQ(back.commands, kMaxEvents);
  m.k(60000);
  EXPECT_EQ(from_msg(m, kBounds, back), "k: step 60000 outside the run's steps 0..59999");
  to_msg(p, m);
  m.diagnoses(kMaxEvents + 1);
  EXPECT_EQ(from_msg(m, kBounds, back), "diagnoses 100001 above 100000");
  to_msg(p, m);
  m.alerts(std::numeric_limits<uint32_t>::max());
  EXPECT_EQ(from_msg(m, kBounds, back), "alerts 4294967295 above 100000");
  to_msg(p, m);
  m.commands(kMaxEvents + 1);
  EXPECT_EQ(from_msg(m, kBounds, back), "commands 100001 above 100000");
}

// --- rfdi/supervisor/alert ------------------------------------------------------------------

void alert(AlertEvent& e) {
  e.alert = Alert{};
  e.alert.id = 7;
  e.alert.severity = Severity::kCritical;
  e.alert.joint = 1;
  e.alert.cls = FaultClass::kFreeSwinging;
  e.alert.k = 40100;
  e.alert.t = 40.1;
  e.alert.text = "joint 2: free_swinging";
  e.alert.response = Action::kBrakeHold;
  e.alert.applied = true;
  e.alert.response_index = 3;
  e.response = Response{};
  e.response.joint = 1;
  e.response.apply_step = 40102;
  e.response.time_scale = 0.75;
  e.response.provisional = true;
  e.source = service::kSupervisor;
  e.acknowledged_by = "";
}

TEST(Translate, AlertCarriesItsResponseRecord) {
  AlertEvent e;
  alert(e);
  msg::Alert m;
  to_msg(e, m);
  EXPECT_EQ(m.joint(), 2);  // people see joints 1..n
  AlertEvent back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.alert.id, 7u);
  EXPECT_EQ(back.alert.severity, Severity::kCritical);
  EXPECT_EQ(back.alert.joint, 1);
  EXPECT_EQ(back.alert.cls, FaultClass::kFreeSwinging);
  EXPECT_EQ(back.alert.text, e.alert.text);
  EXPECT_EQ(back.alert.response_index, 3);
  EXPECT_EQ(back.source, "supervisor");
  EXPECT_EQ(back.response.action, Action::kBrakeHold);
  EXPECT_EQ(back.response.joint, 1);
  EXPECT_EQ(back.response.k, 40100);
  EXPECT_EQ(back.response.apply_step, 40102);
  EXPECT_EQ(back.response.time_scale, 0.75);
  EXPECT_TRUE(back.response.applied);
  EXPECT_TRUE(back.response.provisional);
  // No response record: any negative index on the wire means none.
  m.response_index(std::numeric_limits<int32_t>::min());
  m.response_joint(9);
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.alert.response_index, -1);
}

TEST(Translate, AlertIdsAreCheckedAgainstTheirSource) {
  AlertEvent e;
  alert(e);
  msg::Alert m;
  AlertEvent back;
  struct Case {
    uint64_t id;
    const char* source;
    bool ok;
  };
  const uint64_t c = kControllerAlertBase, p = kPlantAlertBase;
  for (const Case& x : std::vector<Case>{{1, "supervisor", true},
                                         {kMaxEvents, "supervisor", true},
                                         {c + 1, "controller", true},
                                         {c + kMaxEvents, "controller", true},
                                         {p + 1, "plant", true},
                                         {p + kMaxEvents, "plant", true},
                                         {c + 1, "supervisor", false},
                                         {1, "controller", false},
                                         {p + 1, "", false}}) {
    e.alert.id = x.id;
    e.source = x.source;
    to_msg(e, m);
    EXPECT_EQ(from_msg(m, kBounds, back).empty(), x.ok) << x.id << " " << x.source;
  }
  e.source = "supervisor";
  e.alert.id = c + 1;
  to_msg(e, m);
  EXPECT_EQ(from_msg(m, kBounds, back),
            "source \"supervisor\": id 1000001 is in the controller's range");
  const std::string ranges =
      " outside the alert id ranges (1..100000 and the same above 1000000 and 2000000)";
  for (uint64_t id : {uint64_t{0}, uint64_t{kMaxEvents} + 1, c, c + kMaxEvents + 1, p,
                      p + kMaxEvents + 1, std::numeric_limits<uint64_t>::max()}) {
    e.alert.id = id;
    to_msg(e, m);
    EXPECT_EQ(from_msg(m, kBounds, back), "id " + std::to_string(id) + ranges);
  }
}

TEST(Translate, AlertBadFieldsAreRejectedWithTheirNames) {
  AlertEvent e;
  alert(e);
  msg::Alert m;
  AlertEvent back;
  to_msg(e, m);
  m.joint(3);
  EXPECT_EQ(from_msg(m, kBounds, back), "joint 3 outside 0..2");
  to_msg(e, m);
  m.severity(static_cast<msg::Severity>(3));
  EXPECT_EQ(from_msg(m, kBounds, back), "severity 3 unknown");
  to_msg(e, m);
  m.cls(static_cast<msg::FaultClass>(99));
  EXPECT_EQ(from_msg(m, kBounds, back), "cls 99 unknown");
  to_msg(e, m);
  m.response(static_cast<msg::ResponseAction>(9));
  EXPECT_EQ(from_msg(m, kBounds, back), "response 9 unknown");
  to_msg(e, m);
  m.k(60000);
  EXPECT_EQ(from_msg(m, kBounds, back), "k: step 60000 outside the run's steps 0..59999");
  to_msg(e, m);
  m.t(-INFINITY);
  EXPECT_EQ(from_msg(m, kBounds, back), "t is not finite");
  to_msg(e, m);
  m.text("\xED\xA0\x80");
  EXPECT_EQ(from_msg(m, kBounds, back), "text is not valid UTF-8");
  to_msg(e, m);
  m.acknowledged_by("op\xFF");
  EXPECT_EQ(from_msg(m, kBounds, back), "acknowledged_by is not valid UTF-8");
  to_msg(e, m);
  m.source("sup\x80");
  EXPECT_EQ(from_msg(m, kBounds, back), "source is not valid UTF-8");
  to_msg(e, m);
  m.response_index(static_cast<int32_t>(kMaxEvents));
  EXPECT_EQ(from_msg(m, kBounds, back), "response_index 100000 outside 0..99999");
  m.response_index(std::numeric_limits<int32_t>::max());
  EXPECT_EQ(from_msg(m, kBounds, back), "response_index 2147483647 outside 0..99999");
  to_msg(e, m);
  m.response_joint(3);
  EXPECT_EQ(from_msg(m, kBounds, back), "response_joint 3 outside 0..2");
  to_msg(e, m);
  m.response_apply_step(40099);
  EXPECT_EQ(from_msg(m, kBounds, back),
            "response_apply_step 40099 not within 1000000 steps after step 40100");
  to_msg(e, m);
  m.response_time_scale(0.0);
  EXPECT_EQ(from_msg(m, kBounds, back), "response_time_scale 0.000000 outside (0, 1]");
  m.response_time_scale(NAN);
  EXPECT_EQ(from_msg(m, kBounds, back), "response_time_scale nan outside (0, 1]");
}

// --- rfdi/operator/ack ----------------------------------------------------------------------

TEST(Translate, AlertAckRoundTripsAndIsChecked) {
  AckEvent a{kControllerAlertBase + 1, "operator on shift"};
  msg::AlertAck m;
  to_msg(a, m);
  AckEvent back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.id, kControllerAlertBase + 1);
  EXPECT_EQ(back.who, "operator on shift");
  m.who("");
  EXPECT_EQ(from_msg(m, kBounds, back), "");  // who may be empty
  m.id(0);
  EXPECT_EQ(from_msg(m, kBounds, back),
            "id 0 outside the alert id ranges (1..100000 and the same above 1000000 and 2000000)");
  m.id(3);
  m.who("\xC0\x80");
  EXPECT_EQ(from_msg(m, kBounds, back), "who is not valid UTF-8");
  // A long name goes on the wire cut to the IDL's bound.
  to_msg(AckEvent{3, std::string(100, 'x')}, m);
  EXPECT_EQ(m.who().size(), kMaxWho);
  EXPECT_EQ(from_msg(m, kBounds, back), "");
}

// --- rfdi/plant/inject, rfdi/plant/injected -------------------------------------------------

TEST(Translate, FaultInjectionIsCheckedAndAnswered) {
  FaultSpec f;
  f.joint = 1;
  f.type = FaultType::kSaturated;
  f.onset_s = 2.5;
  f.tau_max = 0.66;
  msg::FaultInjection m;
  to_msg(f, 42, "tester", m);
  EXPECT_EQ(m.joint(), 2);
  FaultSpec back;
  ASSERT_EQ(from_msg(m, kBounds, back), "");
  EXPECT_EQ(back.joint, 1);
  EXPECT_EQ(back.type, FaultType::kSaturated);
  EXPECT_EQ(back.onset_s, 2.5);
  EXPECT_EQ(back.tau_max, 0.66);
  EXPECT_EQ(from_msg(m, WireBounds{1, 60000}, back), "joint 2 outside 1..1");
  m.tau_max(-1);
  EXPECT_EQ(from_msg(m, kBounds, back), "tau_max is negative");
  m.tau_max(0.5);
  m.onset_s(std::nan(""));
  EXPECT_EQ(from_msg(m, kBounds, back), "onset_s is not finite");
  m.onset_s(1);
  m.slope(INFINITY);
  EXPECT_EQ(from_msg(m, kBounds, back), "slope is not finite");
  m.slope(0);
  m.type(static_cast<msg::FaultType>(9));
  EXPECT_EQ(from_msg(m, kBounds, back), "type 9 unknown");
  m.type(msg::RAMP_FAULT);
  m.who("\xE2\x82");
  EXPECT_EQ(from_msg(m, kBounds, back), "who is not valid UTF-8");

  InjectionOutcome o;
  o.id = 42;
  o.applied = true;
  o.fault = f;
  o.onset_step = 2500;
  msg::InjectionResult r;
  to_msg(o, r);
  InjectionOutcome o2;
  ASSERT_EQ(from_msg(r, kBounds, o2), "");
  EXPECT_EQ(o2.id, 42u);
  EXPECT_TRUE(o2.applied);
  EXPECT_EQ(o2.onset_step, 2500);
  EXPECT_EQ(o2.fault.joint, 1);
  EXPECT_EQ(o2.fault.type, FaultType::kSaturated);
  EXPECT_EQ(o2.fault.tau_max, 0.66);
  r.onset_step(-3);
  EXPECT_EQ(from_msg(r, kBounds, o2), "onset_step: step -3 outside the run's steps 0..59999");
  r.onset_step(60000);
  EXPECT_EQ(from_msg(r, kBounds, o2), "onset_step: step 60000 outside the run's steps 0..59999");
  to_msg(o, r);
  r.joint(0);
  EXPECT_EQ(from_msg(r, kBounds, o2), "joint 0 outside 1..2");
  to_msg(o, r);
  r.type(static_cast<msg::FaultType>(4));
  EXPECT_EQ(from_msg(r, kBounds, o2), "type 4 unknown");
  // A refusal carries only its reason; that must still be valid UTF-8.
  o.applied = false;
  o.reason = "the run is over";
  o.fault.joint = 6;
  to_msg(o, r);
  ASSERT_EQ(from_msg(r, kBounds, o2), "");
  EXPECT_FALSE(o2.applied);
  EXPECT_EQ(o2.reason, "the run is over");
  r.reason("over \xF8");
  EXPECT_EQ(from_msg(r, kBounds, o2), "reason is not valid UTF-8");
}

// --- rfdi/health ----------------------------------------------------------------------------

void heartbeat(msg::Heartbeat& m) {
  m.name(service::kDetector);
  m.pid(4242);
  m.host("rig-1");
  m.state(msg::RUNNING);
  m.last_step(1200);
  m.steps(1201);
  m.rejected(3);
  m.deadline_misses(0);
  m.period_p50_us(1000.5);
  m.period_p99_us(1010.5);
  m.period_max_us(2500);
  m.detail("");
}

TEST(Translate, HeartbeatIsChecked) {
  msg::Heartbeat m;
  heartbeat(m);
  EXPECT_EQ(check(m, kBounds), "");
  for (const char* name : service::kAll) {
    m.name(name);
    EXPECT_EQ(check(m, kBounds), "") << name;
  }
  m.name("rogue");
  EXPECT_EQ(check(m, kBounds), "name \"rogue\" is not a service");
  m.name("plant\xFF");
  EXPECT_EQ(check(m, kBounds), "name is not valid UTF-8");
  heartbeat(m);
  m.pid(0);
  EXPECT_EQ(check(m, kBounds), "pid 0 outside 1..2147483647");
  m.pid(2147483648u);  // a negative pid_t: kill() would signal a process group
  EXPECT_EQ(check(m, kBounds), "pid 2147483648 outside 1..2147483647");
  heartbeat(m);
  m.state(static_cast<msg::ServiceState>(6));
  EXPECT_EQ(check(m, kBounds), "state 6 unknown");
  heartbeat(m);
  m.last_step(-1);  // nothing processed yet
  m.steps(0);
  EXPECT_EQ(check(m, kBounds), "");
  m.last_step(60000);  // the plant, finished
  m.steps(60000);
  EXPECT_EQ(check(m, kBounds), "");
  m.last_step(-2);
  EXPECT_EQ(check(m, kBounds), "last_step -2 outside -1..60000");
  m.last_step(60001);
  EXPECT_EQ(check(m, kBounds), "last_step 60001 outside -1..60000");
  heartbeat(m);
  m.steps(60001);
  EXPECT_EQ(check(m, kBounds), "steps 60001 above the run's 60000");
  heartbeat(m);
  m.period_p99_us(NAN);
  EXPECT_EQ(check(m, kBounds), "period_p99_us nan is not a finite duration >= 0");
  heartbeat(m);
  m.period_max_us(-1);
  EXPECT_EQ(check(m, kBounds), "period_max_us -1.000000 is not a finite duration >= 0");
  heartbeat(m);
  m.host("\xC3(");
  EXPECT_EQ(check(m, kBounds), "host is not valid UTF-8");
  heartbeat(m);
  m.detail("\xEF\xBF");
  EXPECT_EQ(check(m, kBounds), "detail is not valid UTF-8");
  // Without the run's length (a tool): any step count.
  heartbeat(m);
  m.steps(std::numeric_limits<uint64_t>::max() / 2);
  EXPECT_EQ(check(m, WireBounds{1, kAnySteps}), "");
}

}  // namespace
}  // namespace rfdi::dds
