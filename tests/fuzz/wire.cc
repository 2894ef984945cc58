// libFuzzer: every translator (common/dds/translate.h) on bytes as they would come off the wire.
// The bytes are deserialized with the topic's generated PubSubType into its msg type, as the
// DataReader does, then checked by from_msg (check() for heartbeats). Whatever the bytes, nothing
// crashes, and a sample that is accepted
//   - is inside the bounds (the joint count, the run's steps, the alert id ranges),
//   - has strings that the JSON report can write (nlohmann::json throws on invalid UTF-8),
//   - translates back (to_msg) to a sample that is accepted again and translates to the same
//     bytes: what from_msg let through is exactly what to_msg can say.
// A failed check aborts (a crash to libFuzzer) after naming what broke.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>
#include <nlohmann/json.hpp>

#include "common/dds/names.h"
#include "idl/rfdiPubSubTypes.h"
#include "tests/fuzz/wire.h"

namespace rfdi::fuzz {
namespace {

using eprosima::fastrtps::rtps::SerializedPayload_t;

void require(bool ok, const char* topic, const std::string& what) {
  if (ok) return;
  std::fprintf(stderr, "%s: accepted sample breaks: %s\n", topic, what.c_str());
  std::abort();
}

// As the DataReader does. A payload cut short makes deserialize() return false with the fields
// past the cut as the buffer held them; a reader that does not look at the result delivers that
// sample, so it is translated too. An exception (a boolean byte other than 0 or 1: Fast CDR's
// BadParamException, which the generated code does not catch) leaves the harness with nothing
// to translate.
template <typename Type, typename Msg>
bool decode(const uint8_t* data, size_t size, Msg& m) {
  static Type type;
  SerializedPayload_t payload(static_cast<uint32_t>(size));
  std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  try {
    (void)type.deserialize(&payload, &m);
  } catch (const eprosima::fastcdr::exception::Exception&) {
    return false;
  }
  return true;
}

template <typename Type, typename Msg>
std::vector<uint8_t> encode(Msg& m) {
  static Type type;
  SerializedPayload_t payload(type.m_typeSize);
  if (!type.serialize(&m, &payload)) return {};
  return {payload.data, payload.data + payload.length};
}

void json(const std::string& s, const char* topic, const char* field) {
  try {
    (void)nlohmann::json(s).dump();
  } catch (const nlohmann::json::exception& e) {
    require(false, topic, std::string(field) + ": " + e.what());
  }
}

// to_msg(from_msg(m)) is accepted and stable: one more round gives the same bytes.
template <typename Type, typename Msg, typename Core, typename From, typename To>
void round_trip(const char* topic, const Core& core, From&& from, To&& to) {
  Msg m2;
  to(core, m2);
  Core again{};
  const std::string why = from(m2, again);
  require(why.empty(), topic, "its own translation is rejected: " + why);
  Msg m3;
  to(again, m3);
  require(encode<Type>(m2) == encode<Type>(m3), topic, "a second round trip differs");
}

void in_steps(int64_t k, const dds::WireBounds& b, const char* topic, const char* field) {
  require(k >= 0 && k < b.steps, topic, std::string(field) + " outside the run's steps");
}
void joint_vector(const Vec& v, const dds::WireBounds& b, const char* topic, const char* field) {
  require(v.size() == b.n && v.allFinite(), topic, std::string(field) + ": not n finite values");
}

void state(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::JointState m;
  if (!decode<msg::JointStatePubSubType>(p, size, m)) return;
  JointSample s;
  if (!dds::from_msg(m, b, s).empty()) return;
  in_steps(s.k, b, "JointState", "k");
  joint_vector(s.q, b, "JointState", "q");
  joint_vector(s.dq, b, "JointState", "dq");
  joint_vector(s.tau_applied, b, "JointState", "tau_applied");
  for (int i = b.n; i < kMaxJoints; ++i) require(!s.braked[i], "JointState", "braked beyond n");
  round_trip<msg::JointStatePubSubType, msg::JointState>(
      "JointState", s, [&](const msg::JointState& x, JointSample& c) { return dds::from_msg(x, b, c); },
      [](const JointSample& c, msg::JointState& x) { dds::to_msg(c, x); });
}

void truth(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::PlantTruth m;
  if (!decode<msg::PlantTruthPubSubType>(p, size, m)) return;
  PlantTruth s;
  if (!dds::from_msg(m, b, s).empty()) return;
  in_steps(s.k, b, "PlantTruth", "k");
  joint_vector(s.zeta, b, "PlantTruth", "zeta");
  round_trip<msg::PlantTruthPubSubType, msg::PlantTruth>(
      "PlantTruth", s, [&](const msg::PlantTruth& x, PlantTruth& c) { return dds::from_msg(x, b, c); },
      [](const PlantTruth& c, msg::PlantTruth& x) { dds::to_msg(c, x); });
}

void torque(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::TorqueCommand m;
  if (!decode<msg::TorqueCommandPubSubType>(p, size, m)) return;
  dds::TorqueStep s;
  if (!dds::from_msg(m, b, s).empty()) return;
  in_steps(s.cmd.k, b, "TorqueCommand", "k");
  joint_vector(s.cmd.tau, b, "TorqueCommand", "tau");
  joint_vector(s.q_ref, b, "TorqueCommand", "q_ref");
  require(s.cmd.time_scale >= 0 && s.cmd.time_scale <= 1, "TorqueCommand", "time_scale");
  round_trip<msg::TorqueCommandPubSubType, msg::TorqueCommand>(
      "TorqueCommand", s,
      [&](const msg::TorqueCommand& x, dds::TorqueStep& c) { return dds::from_msg(x, b, c); },
      [](const dds::TorqueStep& c, msg::TorqueCommand& x) { dds::to_msg(c, x); });
}

void residual(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::Residual m;
  if (!decode<msg::ResidualPubSubType>(p, size, m)) return;
  DetectorResult r;
  if (!dds::from_msg(m, b, r).empty()) return;
  in_steps(r.k, b, "Residual", "k");
  joint_vector(r.eps, b, "Residual", "eps");
  Vec mu(b.n);
  for (int i = 0; i < b.n; ++i) mu[i] = m.mu()[i];
  round_trip<msg::ResidualPubSubType, msg::Residual>(
      "Residual", r, [&](const msg::Residual& x, DetectorResult& c) { return dds::from_msg(x, b, c); },
      [&](const DetectorResult& c, msg::Residual& x) { dds::to_msg(c, mu, x); });
}

void detection(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::FaultDetection m;
  if (!decode<msg::FaultDetectionPubSubType>(p, size, m)) return;
  dds::DetectionEvent e;
  if (!dds::from_msg(m, b, e).empty()) return;
  in_steps(e.k, b, "FaultDetection", "k");
  require(e.joint >= 0 && e.joint < b.n, "FaultDetection", "joint");
  round_trip<msg::FaultDetectionPubSubType, msg::FaultDetection>(
      "FaultDetection", e,
      [&](const msg::FaultDetection& x, dds::DetectionEvent& c) { return dds::from_msg(x, b, c); },
      [](const dds::DetectionEvent& c, msg::FaultDetection& x) { dds::to_msg(c, x); });
}

void signature(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::FaultSignature m;
  if (!decode<msg::FaultSignaturePubSubType>(p, size, m)) return;
  Signature s;
  IdentifierMethod method{};
  if (!dds::from_msg(m, b, s, method).empty()) return;
  in_steps(s.k, b, "FaultSignature", "k");
  joint_vector(s.zeta_hat, b, "FaultSignature", "zeta_hat");
  round_trip<msg::FaultSignaturePubSubType, msg::FaultSignature>(
      "FaultSignature", s,
      [&](const msg::FaultSignature& x, Signature& c) {
        IdentifierMethod again{};
        std::string why = dds::from_msg(x, b, c, again);
        if (why.empty()) require(again == method, "FaultSignature", "method changed");
        return why;
      },
      [&](const Signature& c, msg::FaultSignature& x) { dds::to_msg(c, method, x); });
}

void diagnosis(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::FaultDiagnosis m;
  if (!decode<msg::FaultDiagnosisPubSubType>(p, size, m)) return;
  Diagnosis d;
  if (!dds::from_msg(m, b, d).empty()) return;
  require(m.index() < dds::kMaxEvents, "FaultDiagnosis", "index");
  in_steps(d.k, b, "FaultDiagnosis", "k");
  require(d.joint >= 0 && d.joint < b.n, "FaultDiagnosis", "joint");
  const uint32_t index = m.index();
  round_trip<msg::FaultDiagnosisPubSubType, msg::FaultDiagnosis>(
      "FaultDiagnosis", d, [&](const msg::FaultDiagnosis& x, Diagnosis& c) { return dds::from_msg(x, b, c); },
      [&](const Diagnosis& c, msg::FaultDiagnosis& x) { dds::to_msg(c, index, x); });
}

void accommodation(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::AccommodationCommand m;
  if (!decode<msg::AccommodationCommandPubSubType>(p, size, m)) return;
  dds::AccommodationEvent e;
  if (!dds::from_msg(m, b, e).empty()) return;
  require(e.seq >= 1 && e.seq <= dds::kMaxEvents, "AccommodationCommand", "seq");
  in_steps(e.decided_step, b, "AccommodationCommand", "decided_step");
  require(e.cmd.apply_step >= e.decided_step, "AccommodationCommand", "apply_step");
  json(e.reason, "AccommodationCommand", "reason");
  round_trip<msg::AccommodationCommandPubSubType, msg::AccommodationCommand>(
      "AccommodationCommand", e,
      [&](const msg::AccommodationCommand& x, dds::AccommodationEvent& c) { return dds::from_msg(x, b, c); },
      [&](const dds::AccommodationEvent& c, msg::AccommodationCommand& x) { dds::to_msg(c, b.n, x); });
}

void status(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::SupervisorStatus m;
  if (!decode<msg::SupervisorStatusPubSubType>(p, size, m)) return;
  dds::SupervisorProgress s;
  if (!dds::from_msg(m, b, s).empty()) return;
  in_steps(s.k, b, "SupervisorStatus", "k");
  require(s.diagnoses <= dds::kMaxEvents && s.alerts <= dds::kMaxEvents &&
              s.commands <= dds::kMaxEvents,
          "SupervisorStatus", "counts");
  round_trip<msg::SupervisorStatusPubSubType, msg::SupervisorStatus>(
      "SupervisorStatus", s,
      [&](const msg::SupervisorStatus& x, dds::SupervisorProgress& c) { return dds::from_msg(x, b, c); },
      [](const dds::SupervisorProgress& c, msg::SupervisorStatus& x) { dds::to_msg(c, x); });
}

void alert(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::Alert m;
  if (!decode<msg::AlertPubSubType>(p, size, m)) return;
  dds::AlertEvent e;
  if (!dds::from_msg(m, b, e).empty()) return;
  const uint64_t id = e.alert.id;
  const bool supervisor = id >= 1 && id <= dds::kMaxEvents;
  const bool controller = id > dds::kControllerAlertBase && id <= dds::kControllerAlertBase + dds::kMaxEvents;
  const bool plant = id > dds::kPlantAlertBase && id <= dds::kPlantAlertBase + dds::kMaxEvents;
  require((supervisor && e.source == dds::service::kSupervisor) ||
              (controller && e.source == dds::service::kController) ||
              (plant && e.source == dds::service::kPlant),
          "Alert", "id and source");
  in_steps(e.alert.k, b, "Alert", "k");
  require(e.alert.joint >= -1 && e.alert.joint < b.n, "Alert", "joint");
  require(e.alert.response_index >= -1 && e.alert.response_index < static_cast<int>(dds::kMaxEvents),
          "Alert", "response_index");
  json(e.alert.text, "Alert", "text");
  json(e.source, "Alert", "source");
  json(e.acknowledged_by, "Alert", "acknowledged_by");
  round_trip<msg::AlertPubSubType, msg::Alert>(
      "Alert", e, [&](const msg::Alert& x, dds::AlertEvent& c) { return dds::from_msg(x, b, c); },
      [](const dds::AlertEvent& c, msg::Alert& x) { dds::to_msg(c, x); });
}

void ack(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::AlertAck m;
  if (!decode<msg::AlertAckPubSubType>(p, size, m)) return;
  dds::AckEvent e;
  if (!dds::from_msg(m, b, e).empty()) return;
  require(e.id != 0, "AlertAck", "id");
  json(e.who, "AlertAck", "who");
  round_trip<msg::AlertAckPubSubType, msg::AlertAck>(
      "AlertAck", e, [&](const msg::AlertAck& x, dds::AckEvent& c) { return dds::from_msg(x, b, c); },
      [](const dds::AckEvent& c, msg::AlertAck& x) { dds::to_msg(c, x); });
}

void inject(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::FaultInjection m;
  if (!decode<msg::FaultInjectionPubSubType>(p, size, m)) return;
  FaultSpec f;
  if (!dds::from_msg(m, b, f).empty()) return;
  require(f.joint >= 0 && f.joint < b.n, "FaultInjection", "joint");
  const uint64_t id = m.id();
  const std::string who = m.who().to_string();
  json(who, "FaultInjection", "who");
  round_trip<msg::FaultInjectionPubSubType, msg::FaultInjection>(
      "FaultInjection", f, [&](const msg::FaultInjection& x, FaultSpec& c) { return dds::from_msg(x, b, c); },
      [&](const FaultSpec& c, msg::FaultInjection& x) { dds::to_msg(c, id, who, x); });
}

void injected(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::InjectionResult m;
  if (!decode<msg::InjectionResultPubSubType>(p, size, m)) return;
  dds::InjectionOutcome o;
  if (!dds::from_msg(m, b, o).empty()) return;
  json(o.reason, "InjectionResult", "reason");
  if (o.applied) {
    require(o.fault.joint >= 0 && o.fault.joint < b.n, "InjectionResult", "joint");
    in_steps(o.onset_step, b, "InjectionResult", "onset_step");
  }
  round_trip<msg::InjectionResultPubSubType, msg::InjectionResult>(
      "InjectionResult", o,
      [&](const msg::InjectionResult& x, dds::InjectionOutcome& c) { return dds::from_msg(x, b, c); },
      [](const dds::InjectionOutcome& c, msg::InjectionResult& x) { dds::to_msg(c, x); });
}

void health(const uint8_t* p, size_t size, const dds::WireBounds& b) {
  msg::Heartbeat m;
  if (!decode<msg::HeartbeatPubSubType>(p, size, m)) return;
  if (!dds::check(m, b).empty()) return;
  const std::string name = m.name().to_string();
  bool service = false;
  for (const char* s : dds::service::kAll) service = service || name == s;
  require(service, "Heartbeat", "name");
  require(m.pid() > 0 && m.pid() <= 2147483647u, "Heartbeat", "pid");
  require(m.last_step() >= -1 && m.last_step() <= b.steps, "Heartbeat", "last_step");
  json(name, "Heartbeat", "name");
  json(m.host().to_string(), "Heartbeat", "host");
  json(m.detail().to_string(), "Heartbeat", "detail");
}

}  // namespace
}  // namespace rfdi::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rfdi::fuzz;
  if (size < kHeader + 4) return 0;  // a payload starts with its 4-byte encapsulation
  const rfdi::dds::WireBounds b{1 + data[1] % rfdi::kMaxJoints, kSteps[data[2] % kSteps.size()]};
  const uint8_t* p = data + kHeader;
  const size_t n = size - kHeader;
  switch (static_cast<Topic>(data[0] % kTopics)) {
    case kState: state(p, n, b); break;
    case kTruth: truth(p, n, b); break;
    case kTorque: torque(p, n, b); break;
    case kResidual: residual(p, n, b); break;
    case kDetection: detection(p, n, b); break;
    case kSignature: signature(p, n, b); break;
    case kDiagnosis: diagnosis(p, n, b); break;
    case kAccommodation: accommodation(p, n, b); break;
    case kStatus: status(p, n, b); break;
    case kAlert: alert(p, n, b); break;
    case kAck: ack(p, n, b); break;
    case kInject: inject(p, n, b); break;
    case kInjected: injected(p, n, b); break;
    case kHealth: health(p, n, b); break;
    case kTopics: break;
  }
  return 0;
}
