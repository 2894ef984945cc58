// Writes the wire harness's seeds: one valid sample of every topic (two joints, a run of 60000
// steps), in the harness's input format (tests/fuzz/wire.h), one file each in DIR.
//   make_wire_corpus DIR
#include <cstdio>
#include <string>
#include <vector>

#include "common/dds/names.h"
#include "idl/rfdiPubSubTypes.h"
#include "tests/fuzz/wire.h"

namespace rfdi::fuzz {
namespace {

std::string g_dir;

template <typename Type, typename Msg>
void write(const char* name, Topic topic, Msg& m) {
  Type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  if (!type.serialize(&m, &payload)) {
    std::fprintf(stderr, "%s: not serialized\n", name);
    std::exit(1);
  }
  std::vector<uint8_t> bytes{static_cast<uint8_t>(topic), 1, 3};  // 2 joints, 60000 steps
  bytes.insert(bytes.end(), payload.data, payload.data + payload.length);
  const std::string path = g_dir + "/" + name;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size() || std::fclose(f) != 0) {
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    std::exit(1);
  }
}

Vec two(double a, double b) {
  Vec v(2);
  v << a, b;
  return v;
}

void all() {
  JointSample s;
  s.k = 1234;
  s.t = 1.234;
  s.q = two(0.1, -0.2);
  s.dq = two(0.5, 0.25);
  s.tau_applied = two(-3.25, 1.5);
  s.braked[1] = true;
  msg::JointState state;
  dds::to_msg(s, state);
  write<msg::JointStatePubSubType>("state", kState, state);

  PlantTruth t;
  t.k = 1234;
  t.t = 1.234;
  t.q = t.dq = t.ddq = t.zeta = t.zeta_bar = t.brake_torque = two(0.5, -0.5);
  t.fault_active[0] = true;
  msg::PlantTruth truth;
  dds::to_msg(t, truth);
  write<msg::PlantTruthPubSubType>("truth", kTruth, truth);

  dds::TorqueStep q;
  q.cmd.k = 1234;
  q.cmd.tau = two(1.5, -0.5);
  q.cmd.brake[1] = true;
  q.cmd.mode = ControlMode::kDerated;
  q.cmd.time_scale = 0.5;
  q.q_ref = two(0.3, 0.2);
  q.in_force.joint[1] = JointAction::kBrake;
  msg::TorqueCommand torque;
  dds::to_msg(q, torque);
  write<msg::TorqueCommandPubSubType>("torque", kTorque, torque);

  DetectorResult r;
  r.k = 1234;
  r.eps = two(0.01, 0.05);
  r.dead_zone = two(0.0, 0.02);
  r.detected[1] = r.new_detection[1] = true;
  msg::Residual residual;
  dds::to_msg(r, two(0.0375, 0.0132), residual);
  write<msg::ResidualPubSubType>("residual", kResidual, residual);

  msg::FaultDetection detection;
  dds::to_msg(dds::DetectionEvent{1, 1234, 1.234, 0.02, 0.0132}, detection);
  write<msg::FaultDetectionPubSubType>("detection", kDetection, detection);

  Signature g;
  g.k = 1234;
  g.active = true;
  g.zeta_hat = two(0.5, 2.0);
  g.zeta_tau = two(0.1, 0.4);
  g.e = two(1e-4, -1e-4);
  msg::FaultSignature signature;
  dds::to_msg(g, IdentifierMethod::kMomentumObserver, signature);
  write<msg::FaultSignaturePubSubType>("signature", kSignature, signature);

  Diagnosis d;
  d.joint = 1;
  d.cls = FaultClass::kRamp;
  d.k = 1234;
  d.t = 1.234;
  d.fit.cls = FaultClass::kRamp;
  d.fit.confidence = 0.97;
  d.fit.slope = 0.048;
  d.fit.ramp_start = 1.1;
  d.fit.window_s = 0.1;
  d.fit.candidates[static_cast<int>(FaultClass::kRamp)] = 0.97;
  d.fit.candidates[static_cast<int>(FaultClass::kFreeSwinging)] = 0.03;
  msg::FaultDiagnosis diagnosis;
  dds::to_msg(d, 3, diagnosis);
  write<msg::FaultDiagnosisPubSubType>("diagnosis", kDiagnosis, diagnosis);

  dds::AccommodationEvent a;
  a.seq = 2;
  a.decided_step = 1234;
  a.cmd.apply_step = 1236;
  a.cmd.joint[0] = JointAction::kProbe;
  a.cmd.probe_torque[0] = 2.25;
  a.cmd.joint[1] = JointAction::kCutBrake;
  a.cmd.time_scale = 0.75;
  a.cmd.stop = true;
  a.reason = "joint 2: ramp (confidence 0.97): cut_brake_stop applied";
  msg::AccommodationCommand command;
  dds::to_msg(a, 2, command);
  write<msg::AccommodationCommandPubSubType>("accommodation", kAccommodation, command);

  msg::SupervisorStatus status;
  dds::to_msg(dds::SupervisorProgress{1234, 3, 2, 1}, status);
  write<msg::SupervisorStatusPubSubType>("status", kStatus, status);

  dds::AlertEvent e;
  e.alert.id = 2;
  e.alert.severity = Severity::kCritical;
  e.alert.joint = 1;
  e.alert.cls = FaultClass::kRamp;
  e.alert.k = 1234;
  e.alert.t = 1.234;
  e.alert.text = "joint 2: ramp (confidence 0.97, slope 0.0480 N*m/s): cut_brake_stop applied";
  e.alert.response = Action::kCutBrakeStop;
  e.alert.applied = true;
  e.alert.response_index = 1;
  e.response.joint = 1;
  e.response.apply_step = 1236;
  e.response.time_scale = 1.0;
  e.source = dds::service::kSupervisor;
  msg::Alert alert;
  dds::to_msg(e, alert);
  write<msg::AlertPubSubType>("alert", kAlert, alert);
  e.alert.id = dds::kControllerAlertBase + 1;
  e.alert.joint = -1;
  e.alert.response_index = -1;
  e.alert.text = "supervisor stopped answering: safe_stop applied by the controller";
  e.source = dds::service::kController;
  e.acknowledged_by = "operator";
  e.alert.acknowledged = true;
  dds::to_msg(e, alert);
  write<msg::AlertPubSubType>("alert-controller", kAlert, alert);

  msg::AlertAck ack;
  dds::to_msg(dds::AckEvent{2, "operator"}, ack);
  write<msg::AlertAckPubSubType>("ack", kAck, ack);

  FaultSpec f;
  f.joint = 0;
  f.type = FaultType::kSaturated;
  f.onset_s = 2.5;
  f.tau_max = 0.66;
  msg::FaultInjection inject;
  dds::to_msg(f, 42, "tester", inject);
  write<msg::FaultInjectionPubSubType>("inject", kInject, inject);

  dds::InjectionOutcome o;
  o.id = 42;
  o.applied = true;
  o.fault = f;
  o.onset_step = 2500;
  msg::InjectionResult injected;
  dds::to_msg(o, injected);
  write<msg::InjectionResultPubSubType>("injected", kInjected, injected);
  o.applied = false;
  o.reason = "the run is over";
  dds::to_msg(o, injected);
  write<msg::InjectionResultPubSubType>("injected-refused", kInjected, injected);

  msg::Heartbeat beat;
  beat.name(dds::service::kSupervisor);
  beat.pid(4242);
  beat.host("rig-1");
  beat.state(msg::RUNNING);
  beat.last_step(1234);
  beat.steps(1235);
  beat.period_p50_us(1000.5);
  beat.period_p99_us(1010.5);
  beat.period_max_us(2500);
  beat.detail("3 overruns");
  write<msg::HeartbeatPubSubType>("health", kHealth, beat);
}

}  // namespace
}  // namespace rfdi::fuzz

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_wire_corpus DIR\n");
    return 2;
  }
  rfdi::fuzz::g_dir = argv[1];
  rfdi::fuzz::all();
  return 0;
}
