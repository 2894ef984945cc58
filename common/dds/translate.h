// One translator per topic: between the IDL types (idl/rfdi.idl, generated) and the core's
// Eigen structs. to_msg() copies; from_msg() checks what came off the wire and returns the reason
// it is rejected ("" if accepted): a wrong joint count, a non-finite value, an out-of-range enum
// or joint. Neither allocates once the message's sequences have grown to n (they are reused).
// No DDS entity here: tested without a participant (tests/unit/translate_test.cc).
#pragma once

#include <string>

#include "common/control/accommodation.h"
#include "common/fdi/detector.h"
#include "common/fdi/identifier.h"
#include "common/plant/fault.h"
#include "common/supervise/supervisor.h"
#include "common/util/samples.h"
#include "idl/rfdi.h"

namespace rfdi::dds {

// rfdi/plant/state
void to_msg(const JointSample& s, msg::JointState& m);
[[nodiscard]] std::string from_msg(const msg::JointState& m, int n, JointSample& s);

// rfdi/plant/truth
void to_msg(const PlantTruth& s, msg::PlantTruth& m);
[[nodiscard]] std::string from_msg(const msg::PlantTruth& m, int n, PlantTruth& s);

// rfdi/plant/inject (joint checked against 1..n; finite values; tau_max >= 0)
void to_msg(const FaultSpec& f, uint64_t id, const std::string& who, msg::FaultInjection& m);
[[nodiscard]] std::string from_msg(const msg::FaultInjection& m, int n, FaultSpec& f);

// rfdi/plant/injected
struct InjectionOutcome {
  uint64_t id = 0;
  bool applied = false;
  FaultSpec fault;         // as applied: onset_s is when it applies
  int64_t onset_step = 0;
  std::string reason;      // why it was refused
};
void to_msg(const InjectionOutcome& o, msg::InjectionResult& m);
[[nodiscard]] std::string from_msg(const msg::InjectionResult& m, int n, InjectionOutcome& o);

// rfdi/control/torque: the command, the reference position it tracked, and the accommodation in
// force when it was computed.
struct TorqueStep {
  TorqueCommand cmd;
  Vec q_ref;
  AccommodationCommand in_force;
};
void to_msg(const TorqueStep& s, msg::TorqueCommand& m);
[[nodiscard]] std::string from_msg(const msg::TorqueCommand& m, int n, TorqueStep& s);

// rfdi/detector/residual (mu: the thresholds in force)
void to_msg(const DetectorResult& r, const Vec& mu, msg::Residual& m);
[[nodiscard]] std::string from_msg(const msg::Residual& m, int n, DetectorResult& r);

// rfdi/identifier/signature
void to_msg(const Signature& s, IdentifierMethod method, msg::FaultSignature& m);
[[nodiscard]] std::string from_msg(const msg::FaultSignature& m, int n, Signature& s,
                                   IdentifierMethod& method);

// rfdi/supervisor/diagnosis (index: the diagnosis' position in the supervisor's history)
void to_msg(const Diagnosis& d, uint32_t index, msg::FaultDiagnosis& m);
[[nodiscard]] std::string from_msg(const msg::FaultDiagnosis& m, int n, Diagnosis& d);

// rfdi/supervisor/accommodation
struct AccommodationEvent {
  uint32_t seq = 0;  // 1, 2, ...
  int64_t decided_step = 0;
  AccommodationCommand cmd;
  std::string reason;
};
void to_msg(const AccommodationEvent& e, int n, msg::AccommodationCommand& m);
[[nodiscard]] std::string from_msg(const msg::AccommodationCommand& m, int n,
                                   AccommodationEvent& e);

// rfdi/supervisor/alert: the alert and, if it announces one, its response record.
struct AlertEvent {
  Alert alert;
  Response response;  // valid if alert.response_index >= 0
  std::string source;
  std::string acknowledged_by;
};
void to_msg(const AlertEvent& e, msg::Alert& m);
[[nodiscard]] std::string from_msg(const msg::Alert& m, int n, AlertEvent& e);

}  // namespace rfdi::dds
