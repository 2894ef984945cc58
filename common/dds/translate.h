// One translator per topic: between the IDL types (idl/rfdi.idl, generated) and the core's
// Eigen structs. to_msg() copies; from_msg() checks what came off the wire and returns the reason
// it is rejected ("" if accepted), naming the field: a wrong joint count, a non-finite value, an
// enum value the IDL does not have, a step outside the run, a joint, index or id outside the
// bounds the IDL and the QoS imply, a string that is not valid UTF-8 (the JSON report would throw
// on it) or longer than its IDL bound. Enums are mapped by explicit tables, never by their
// numbers. Neither allocates once the message's sequences have grown to n (they are reused),
// except for the strings of events. No DDS entity here: tested without a participant
// (tests/unit/translate_test.cc) and fuzzed (tests/fuzz/).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include "common/control/accommodation.h"
#include "common/fdi/detector.h"
#include "common/fdi/identifier.h"
#include "common/plant/fault.h"
#include "common/supervise/supervisor.h"
#include "common/util/samples.h"
#include "idl/rfdi.h"

namespace rfdi::dds {

// What a sample of this run may hold: n joints (vectors of exactly n values, joints 1..n) and
// steps k in [0, steps).
struct WireBounds {
  int n;
  int64_t steps;
};
// No bound on the steps (only k >= 0): the transitional overloads below, and tools that read a
// topic without knowing the run's length.
inline constexpr int64_t kAnySteps = std::numeric_limits<int64_t>::max();

// The most events one run can hold: the event topics' resource limits (max_instances in
// deploy/dds/local.xml and udp.xml) let a writer keep at most this many instances (diagnosis
// indexes, command seqs, alert ids of one writer), so no index, seq, id or count beyond it
// belongs to a run. It also bounds what a reader that indexes by them may allocate.
inline constexpr uint32_t kMaxEvents = 100000;

// Alert ids (see names.h): the supervisor counts from 1, the controller from
// kControllerAlertBase + 1, the plant from kPlantAlertBase + 1; each at most kMaxEvents.
inline constexpr uint64_t kPlantAlertBase = 2000000;
static_assert(kMaxEvents <= 1000000, "alert id ranges of the three writers must not overlap");

// The most steps from a decision to the step it is in force (supervisor.latency_steps' range in
// the configuration): apply_step - decided_step of a command or a response record.
inline constexpr int64_t kMaxLatencySteps = 1000000;

// The string bounds of the IDL.
inline constexpr size_t kMaxReason = 255, kMaxText = 255, kMaxWho = 63, kMaxSource = 31,
                        kMaxInjectionReason = 127, kMaxServiceName = 31, kMaxHost = 63,
                        kMaxDetail = 255;

// The enums, both ways, by explicit tables. to_wire() maps every core value; from_wire() is
// false for a wire value the IDL does not list (out is then untouched).
[[nodiscard]] msg::ControlMode to_wire(ControlMode v);
[[nodiscard]] bool from_wire(msg::ControlMode v, ControlMode& out);
[[nodiscard]] msg::JointAction to_wire(JointAction v);
[[nodiscard]] bool from_wire(msg::JointAction v, JointAction& out);
[[nodiscard]] msg::FaultClass to_wire(FaultClass v);
[[nodiscard]] bool from_wire(msg::FaultClass v, FaultClass& out);
[[nodiscard]] msg::FaultType to_wire(FaultType v);
[[nodiscard]] bool from_wire(msg::FaultType v, FaultType& out);
[[nodiscard]] msg::Severity to_wire(Severity v);
[[nodiscard]] bool from_wire(msg::Severity v, Severity& out);
[[nodiscard]] msg::ResponseAction to_wire(Action v);
[[nodiscard]] bool from_wire(msg::ResponseAction v, Action& out);
[[nodiscard]] msg::IdentifierMethod to_wire(IdentifierMethod v);
[[nodiscard]] bool from_wire(msg::IdentifierMethod v, IdentifierMethod& out);
// ServiceState has no core type: true if the IDL lists it.
[[nodiscard]] bool known(msg::ServiceState v);

// Valid UTF-8 (RFC 3629: no overlong form, no surrogate, at most U+10FFFF).
[[nodiscard]] bool valid_utf8(std::string_view s);
// `s` cut to at most `max` bytes at a character boundary (to_msg: a string bound of the IDL).
[[nodiscard]] std::string fit(const std::string& s, size_t max);

// rfdi/plant/state
void to_msg(const JointSample& s, msg::JointState& m);
[[nodiscard]] std::string from_msg(const msg::JointState& m, const WireBounds& b, JointSample& s);

// rfdi/plant/truth
void to_msg(const PlantTruth& s, msg::PlantTruth& m);
[[nodiscard]] std::string from_msg(const msg::PlantTruth& m, const WireBounds& b, PlantTruth& s);

// rfdi/plant/inject (joint checked against 1..n; finite values; tau_max >= 0; who: UTF-8)
void to_msg(const FaultSpec& f, uint64_t id, const std::string& who, msg::FaultInjection& m);
[[nodiscard]] std::string from_msg(const msg::FaultInjection& m, const WireBounds& b, FaultSpec& f);

// rfdi/plant/injected
struct InjectionOutcome {
  uint64_t id = 0;
  bool applied = false;
  FaultSpec fault;         // as applied: onset_s is when it applies
  int64_t onset_step = 0;
  std::string reason;      // why it was refused
};
void to_msg(const InjectionOutcome& o, msg::InjectionResult& m);
[[nodiscard]] std::string from_msg(const msg::InjectionResult& m, const WireBounds& b,
                                   InjectionOutcome& o);

// rfdi/control/torque: the command, the reference position it tracked, and the accommodation in
// force when it was computed.
struct TorqueStep {
  TorqueCommand cmd;
  Vec q_ref;
  AccommodationCommand in_force;
};
void to_msg(const TorqueStep& s, msg::TorqueCommand& m);
[[nodiscard]] std::string from_msg(const msg::TorqueCommand& m, const WireBounds& b, TorqueStep& s);

// rfdi/detector/residual (mu: the thresholds in force)
void to_msg(const DetectorResult& r, const Vec& mu, msg::Residual& m);
[[nodiscard]] std::string from_msg(const msg::Residual& m, const WireBounds& b, DetectorResult& r);

// rfdi/detector/detection: one event per detected joint.
struct DetectionEvent {
  int joint = 0;  // 0-based
  int64_t k = 0;
  double t = 0.0;
  double dead_zone = 0.0;  // D[eps] at the detection, N*m
  double mu = 0.0;         // the joint's threshold, N*m
};
void to_msg(const DetectionEvent& e, msg::FaultDetection& m);
[[nodiscard]] std::string from_msg(const msg::FaultDetection& m, const WireBounds& b,
                                   DetectionEvent& e);

// rfdi/identifier/signature
void to_msg(const Signature& s, IdentifierMethod method, msg::FaultSignature& m);
[[nodiscard]] std::string from_msg(const msg::FaultSignature& m, const WireBounds& b, Signature& s,
                                   IdentifierMethod& method);

// rfdi/supervisor/diagnosis (index: the diagnosis' position in the supervisor's history,
// < kMaxEvents, so index + 1 never wraps)
void to_msg(const Diagnosis& d, uint32_t index, msg::FaultDiagnosis& m);
[[nodiscard]] std::string from_msg(const msg::FaultDiagnosis& m, const WireBounds& b, Diagnosis& d);

// rfdi/supervisor/accommodation
struct AccommodationEvent {
  uint32_t seq = 0;  // 1, 2, ... (at most kMaxEvents)
  int64_t decided_step = 0;
  AccommodationCommand cmd;
  std::string reason;
};
void to_msg(const AccommodationEvent& e, int n, msg::AccommodationCommand& m);
[[nodiscard]] std::string from_msg(const msg::AccommodationCommand& m, const WireBounds& b,
                                   AccommodationEvent& e);

// rfdi/supervisor/status: the last step the supervisor processed and how many events it had
// issued up to then (each at most kMaxEvents).
struct SupervisorProgress {
  int64_t k = 0;
  uint32_t diagnoses = 0;
  uint32_t alerts = 0;
  uint32_t commands = 0;
};
void to_msg(const SupervisorProgress& p, msg::SupervisorStatus& m);
[[nodiscard]] std::string from_msg(const msg::SupervisorStatus& m, const WireBounds& b,
                                   SupervisorProgress& p);

// rfdi/supervisor/alert: the alert and, if it announces one, its response record. The id must
// lie in the range of the service named as its source (supervisor, controller or plant).
struct AlertEvent {
  Alert alert;
  Response response;  // valid if alert.response_index >= 0 (< kMaxEvents)
  std::string source;
  std::string acknowledged_by;
};
void to_msg(const AlertEvent& e, msg::Alert& m);
[[nodiscard]] std::string from_msg(const msg::Alert& m, const WireBounds& b, AlertEvent& e);

// rfdi/operator/ack: the id must be one an alert can have; who may be empty.
struct AckEvent {
  uint64_t id = 0;
  std::string who;
};
void to_msg(const AckEvent& e, msg::AlertAck& m);
[[nodiscard]] std::string from_msg(const msg::AlertAck& m, const WireBounds& b, AckEvent& e);

// rfdi/health: the heartbeat is kept as it came (HealthMonitor), so this only checks it: name one
// of the six services, pid in 1..INT32_MAX (a pid_t), state known, last_step in [-1, steps] (-1:
// none yet; the plant reports steps once finished), steps at most the run's, periods finite and
// >= 0, strings UTF-8.
[[nodiscard]] std::string check(const msg::Heartbeat& m, const WireBounds& b);

// transitional: the joint count alone, steps unbounded (kAnySteps), until every service passes
// its WireBounds.
[[nodiscard]] std::string from_msg(const msg::JointState& m, int n, JointSample& s);
[[nodiscard]] std::string from_msg(const msg::PlantTruth& m, int n, PlantTruth& s);
[[nodiscard]] std::string from_msg(const msg::FaultInjection& m, int n, FaultSpec& f);
[[nodiscard]] std::string from_msg(const msg::InjectionResult& m, int n, InjectionOutcome& o);
[[nodiscard]] std::string from_msg(const msg::TorqueCommand& m, int n, TorqueStep& s);
[[nodiscard]] std::string from_msg(const msg::Residual& m, int n, DetectorResult& r);
[[nodiscard]] std::string from_msg(const msg::FaultSignature& m, int n, Signature& s,
                                   IdentifierMethod& method);
[[nodiscard]] std::string from_msg(const msg::FaultDiagnosis& m, int n, Diagnosis& d);
[[nodiscard]] std::string from_msg(const msg::AccommodationCommand& m, int n,
                                   AccommodationEvent& e);
[[nodiscard]] std::string from_msg(const msg::Alert& m, int n, AlertEvent& e);

}  // namespace rfdi::dds
