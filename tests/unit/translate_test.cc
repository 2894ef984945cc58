// The translators between the IDL types and the core's structs, without DDS: a round trip is
// exact, and what a wrong peer could send is rejected with its reason.
#include <gtest/gtest.h>

#include <cmath>

#include "common/dds/translate.h"

namespace rfdi::dds {
namespace {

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
}

TEST(Translate, JointStateRoundTripIsExact) {
  JointSample s;
  sample(s);
  msg::JointState m;
  to_msg(s, m);
  JointSample back;
  ASSERT_EQ(from_msg(m, 2, back), "");
  EXPECT_EQ(back.k, s.k);
  EXPECT_EQ(back.t, s.t);
  EXPECT_EQ(back.q, s.q);
  EXPECT_EQ(back.dq, s.dq);  // bit for bit: lockstep equals sim through this
  EXPECT_EQ(back.tau_applied, s.tau_applied);
}

TEST(Translate, WrongJointCountIsRejectedWithItsReason) {
  JointSample s;
  sample(s);
  msg::JointState m;
  to_msg(s, m);
  m.q({0.1, 0.2, 0.3});
  JointSample back;
  EXPECT_EQ(from_msg(m, 2, back), "q: 3 values, expected 2 (one per joint)");
}

TEST(Translate, NonFiniteValuesAreRejected) {
  JointSample s;
  sample(s);
  msg::JointState m;
  to_msg(s, m);
  m.dq()[1] = NAN;
  JointSample back;
  EXPECT_EQ(from_msg(m, 2, back), "dq[2] is not finite");
  to_msg(s, m);
  m.t(INFINITY);
  EXPECT_EQ(from_msg(m, 2, back), "t is not finite");
  to_msg(s, m);
  m.k(-5);
  EXPECT_EQ(from_msg(m, 2, back), "step -5 is negative");
}

TEST(Translate, AlertCarriesItsResponseRecord) {
  AlertEvent e;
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
  e.response.joint = 1;
  e.response.apply_step = 40102;
  e.response.time_scale = 0.75;
  e.source = "supervisor";
  msg::Alert m;
  to_msg(e, m);
  EXPECT_EQ(m.joint(), 2);  // people see joints 1..n
  AlertEvent back;
  ASSERT_EQ(from_msg(m, 2, back), "");
  EXPECT_EQ(back.alert.id, 7u);
  EXPECT_EQ(back.alert.joint, 1);
  EXPECT_EQ(back.alert.text, e.alert.text);
  EXPECT_EQ(back.response.action, Action::kBrakeHold);
  EXPECT_EQ(back.response.k, 40100);
  EXPECT_EQ(back.response.apply_step, 40102);
  EXPECT_EQ(back.response.time_scale, 0.75);
  EXPECT_TRUE(back.response.applied);
  m.joint(3);
  EXPECT_EQ(from_msg(m, 2, back), "joint 3 outside 1..2");
  m.joint(2);
  m.response(static_cast<msg::ResponseAction>(99));
  EXPECT_EQ(from_msg(m, 2, back), "response unknown");
}

TEST(Translate, AccommodationCommandIsChecked) {
  AccommodationEvent e;
  e.seq = 2;
  e.decided_step = 100;
  e.cmd.apply_step = 102;
  e.cmd.joint[1] = JointAction::kBrake;
  e.cmd.time_scale = 0.5;
  e.cmd.stop = true;
  e.reason = "joint 2: free_swinging";
  msg::AccommodationCommand m;
  to_msg(e, 2, m);
  AccommodationEvent back;
  ASSERT_EQ(from_msg(m, 2, back), "");
  EXPECT_EQ(back.cmd.joint[1], JointAction::kBrake);
  EXPECT_EQ(back.cmd.apply_step, 102);
  EXPECT_TRUE(back.cmd.stop);
  m.time_scale(1.5);
  EXPECT_EQ(from_msg(m, 2, back), "time_scale 1.500000 outside (0, 1]");
  m.time_scale(0.5);
  m.seq(0);
  EXPECT_EQ(from_msg(m, 2, back), "seq 0 (commands count from 1)");
}

TEST(Translate, TorqueCommandCarriesTheAccommodationInForce) {
  TorqueStep t;
  t.cmd.k = 9;
  t.cmd.tau = Vec::Constant(2, 1.5);
  t.cmd.brake[0] = true;
  t.cmd.mode = ControlMode::kStopping;
  t.cmd.time_scale = 0.25;
  t.q_ref = Vec::Constant(2, 0.3);
  t.in_force.joint[0] = JointAction::kCutBrake;
  t.in_force.stop = true;
  msg::TorqueCommand m;
  to_msg(t, m);
  TorqueStep back;
  ASSERT_EQ(from_msg(m, 2, back), "");
  EXPECT_TRUE(back.cmd.brake[0]);
  EXPECT_FALSE(back.cmd.brake[1]);
  EXPECT_EQ(back.cmd.mode, ControlMode::kStopping);
  EXPECT_EQ(back.in_force.joint[0], JointAction::kCutBrake);
  EXPECT_TRUE(back.in_force.stop);
  m.brake({true});
  EXPECT_EQ(from_msg(m, 2, back), "brake: 1 values, expected 2");
}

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
  ASSERT_EQ(from_msg(m, 2, back), "");
  EXPECT_EQ(back.joint, 1);
  EXPECT_EQ(back.type, FaultType::kSaturated);
  EXPECT_EQ(back.onset_s, 2.5);
  EXPECT_EQ(back.tau_max, 0.66);
  EXPECT_EQ(from_msg(m, 1, back), "joint 2 outside 1..1");
  m.joint(2);
  m.tau_max(-1);
  EXPECT_EQ(from_msg(m, 2, back), "tau_max is negative");
  m.tau_max(0.5);
  m.onset_s(std::nan(""));
  EXPECT_EQ(from_msg(m, 2, back), "onset_s is not finite");
  m.onset_s(1);
  m.type(static_cast<msg::FaultType>(9));
  EXPECT_EQ(from_msg(m, 2, back), "fault type 9 unknown");

  InjectionOutcome o;
  o.id = 42;
  o.applied = true;
  o.fault = f;
  o.onset_step = 2500;
  msg::InjectionResult r;
  to_msg(o, r);
  InjectionOutcome o2;
  ASSERT_EQ(from_msg(r, 2, o2), "");
  EXPECT_EQ(o2.id, 42u);
  EXPECT_TRUE(o2.applied);
  EXPECT_EQ(o2.onset_step, 2500);
  EXPECT_EQ(o2.fault.tau_max, 0.66);
  r.onset_step(-3);
  EXPECT_EQ(from_msg(r, 2, o2), "step -3 is negative");
  // A refusal carries only its reason.
  o.applied = false;
  o.reason = "the run is over";
  o.fault.joint = 6;
  to_msg(o, r);
  ASSERT_EQ(from_msg(r, 2, o2), "");
  EXPECT_FALSE(o2.applied);
  EXPECT_EQ(o2.reason, "the run is over");
}

}  // namespace
}  // namespace rfdi::dds
