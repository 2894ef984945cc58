// The supervisor's logic (DESIGN.md section 4), free of any transport: it reads the detector's
// and the identifier's outputs, keeps a diagnosis per joint (revisable), picks a response from the
// class -> response table, and raises alerts as data.
//
// With apply_responses the responses become AccommodationCommands that take effect at the
// declared step k + L (L = latency_steps), which is what lets sim and lockstep agree bit for bit;
// without it (advisory, as in the seed's experiments) alerts recommend and the arm is untouched.
// Once a response has acted on a joint, its diagnosis is frozen: the joint no longer moves as the
// fault made it, so its signature says nothing new.
//
// step() allocates only when something happens (an alert's text); steady state allocates nothing.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/control/accommodation.h"
#include "common/fdi/detector.h"
#include "common/fdi/identifier.h"
#include "common/model/robot_model.h"
#include "common/supervise/classifier.h"

namespace rfdi {

// kSafeStop is the response to a lost service (DESIGN.md section 4): every joint braked, power on.
enum class Action : uint8_t { kNone, kBrakeHold, kCutBrakeStop, kDerate, kContinueHealthy,
                              kControlledStop, kSafeStop };
enum class Severity : uint8_t { kInfo, kWarning, kCritical };
[[nodiscard]] std::string_view action_name(Action a);
[[nodiscard]] std::string_view severity_name(Severity s);

struct ResponseRule {
  Action action = Action::kControlledStop;
  Severity severity = Severity::kCritical;
};

struct SupervisorParams {
  double dt = 0.001;
  bool apply_responses = true;
  int latency_steps = 2;
  int classify_period_steps = 50;
  double min_time_scale = 0.2;
  // Consecutive evaluations a new class must win before it revises a diagnosis.
  int revise_after = 3;
  ClassifierParams classifier;
  // Indexed by FaultClass.
  std::array<ResponseRule, 6> rules{};
  // For the derate: trajectory amplitude and frequency, and the model's friction and inertia.
  double amplitude = 0.8, frequency = 1.0;
};

struct Diagnosis {
  int joint = 0;  // 0-based
  FaultClass cls = FaultClass::kNone;
  int64_t k = 0;
  double t = 0.0;
  ClassFit fit;
};

struct Response {
  int joint = -1;  // 0-based; -1: the whole arm
  Action action = Action::kNone;
  int64_t k = 0;          // decided at
  int64_t apply_step = 0; // in force from
  double t = 0.0;
  bool applied = false;
  double time_scale = 1.0;  // derate target
};

struct Alert {
  uint64_t id = 0;
  Severity severity = Severity::kInfo;
  int joint = -1;
  FaultClass cls = FaultClass::kNone;
  int64_t k = 0;
  double t = 0.0;
  std::string text;
  Action response = Action::kNone;
  bool applied = false;
  bool acknowledged = false;
  int response_index = -1;  // the Response this alert announces, or -1
};

// The supervisor's history as the report reads it: the supervisor's own vectors in sim, the
// recorder's copies of the events it received over DDS in the distributed system.
struct SupervisorRecord {
  const std::vector<Diagnosis>& diagnoses;
  const std::vector<Response>& responses;
  const std::vector<Alert>& alerts;
};

// What one step produced: counts index the history vectors from their previous sizes.
struct SupervisorStep {
  int new_diagnoses = 0;
  int new_alerts = 0;
  std::optional<AccommodationCommand> command;
};

class Supervisor {
 public:
  Supervisor(const RobotModel& model, SupervisorParams params);

  const SupervisorStep& step(const JointSample& s, const DetectorResult& det, const Signature& sig);

  // Marks alert `id` acknowledged; false if there is no such alert.
  bool acknowledge(uint64_t id);

  // A service stopped answering (heartbeat or stream silent): raises a critical alert naming it and,
  // with apply_responses, a safe stop (every joint braked) in force from step k + L. `k` is the
  // last step the supervisor processed. Allocates (an alert's text).
  const SupervisorStep& service_lost(const std::string& service, const std::string& why,
                                     int64_t k, double t);

  [[nodiscard]] const std::vector<Diagnosis>& diagnoses() const { return diagnoses_; }
  [[nodiscard]] const std::vector<Response>& responses() const { return responses_; }
  [[nodiscard]] const std::vector<Alert>& alerts() const { return alerts_; }
  [[nodiscard]] FaultClass current_class(int joint) const { return current_[joint].cls; }
  [[nodiscard]] const AccommodationCommand& command() const { return cmd_; }
  [[nodiscard]] SupervisorRecord record() const { return {diagnoses_, responses_, alerts_}; }

 private:
  void raise(Severity sev, int joint, FaultClass cls, int64_t k, double t, std::string text,
             Action response, bool applied);
  void respond(int joint, FaultClass cls, const ClassFit& fit, const JointSample& s);
  [[nodiscard]] double derate_scale(int joint, double tau_max) const;

  const RobotModel& model_;
  SupervisorParams p_;
  int n_;
  Classifier classifier_;
  std::vector<Diagnosis> current_;
  std::vector<FaultClass> pending_;
  std::vector<int> pending_count_;
  std::vector<bool> frozen_;
  std::vector<Diagnosis> diagnoses_;
  std::vector<Response> responses_;
  std::vector<Alert> alerts_;
  AccommodationCommand cmd_;
  uint64_t next_alert_id_ = 1;
  SupervisorStep out_;
};

}  // namespace rfdi
