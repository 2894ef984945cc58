// The supervisor's logic (README "How it works"), free of any transport: it reads the detector's
// and the identifier's outputs, keeps a diagnosis per joint (revisable), picks a response from the
// class -> response table, and raises alerts as data.
//
// Diagnoses are honest: until the evidence separates the classes a
// diagnosis is `undetermined` and lists the candidates with their probabilities; it commits to a
// class only as SupervisorParams' commitment rule allows. An undetermined update is published as
// a diagnosis but raises no alert; a commitment or a committed change does.
//
// Responses are staged: at a joint's first evaluation after its detection, a provisional response
// safe for every class still possible: brake_hold (brake the joint, bring the arm to a
// controlled stop) if free-swinging, ramp or unknown is possible, nothing while only locked or
// saturated are (neither needs the arm stopped, and both stay observable while it moves). Once
// the class is committed, the class's own response from the table. A braked joint's signature
// shows the brake, not the actuator, so the classifier ignores it while braked. With
// release_watch, an applied, braked, undetermined joint is tested once the arm is at rest, and
// braked again whenever it moves. First (with a release probe) it is commanded a torque a little
// over its friction: an actuator that delivers what it is asked, up to a clamp, moves it the way
// it was pushed, and a joint that then stays still at zero command is committed saturated (at
// zero command alone a saturated joint is as still as a free-swinging one); one that moves on at
// zero command, or moved against the push, is a ramp (its actuator pushes on its own). A joint
// still under the probe is released at zero command: it moves, a ramp; it stays still longer than
// the slowest ramp of interest would take to move it (see SupervisorParams::coulomb_smoothing),
// free-swinging (which a lock, still too, ties with: see the README's true ties). A released joint
// at rest shows no torque (friction takes it), so the classifier does not take its samples.
//
// With apply_responses the responses become AccommodationCommands that take effect at the
// declared step k + L (L = latency_steps), which is what lets sim and lockstep agree bit for bit;
// without it (advisory, as in the seed's experiments) alerts recommend and the arm is untouched.
// Once a response has acted on a joint, its diagnosis is frozen: the joint no longer moves as the
// fault made it, so its signature says nothing new.
//
// step() allocates only when something happens (an alert's text); steady state allocates nothing.
#pragma once

#include <cmath>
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

// kSafeStop is the response to a lost service: every joint braked, power on.
// kReleaseWatch: a joint braked before its class was known is released at zero command, power
// on, while the rest of the arm is held at rest, and braked again the moment it moves.
// kReleaseProbe: such a joint, still at zero command, is commanded a probe torque (JointAction
// kProbe), and braked again the moment it moves.
enum class Action : uint8_t { kNone, kBrakeHold, kCutBrakeStop, kDerate, kContinueHealthy,
                              kControlledStop, kSafeStop, kReleaseWatch, kReleaseProbe };
enum class Severity : uint8_t { kInfo, kWarning, kCritical };
[[nodiscard]] std::string_view action_name(Action a);
[[nodiscard]] std::string_view severity_name(Severity s);

struct ResponseRule {
  Action action = Action::kControlledStop;
  Severity severity = Severity::kCritical;
};

// No defaults: unset (NaN, -1) until the configuration sets it (rfdi::default_params()).
struct SupervisorParams {
  double dt = NAN;
  bool apply_responses = false;
  int latency_steps = -1;
  int classify_period_steps = -1;
  double min_time_scale = NAN;
  // Commitment (see Supervisor): a diagnosis commits to its leading class once that class has
  // had probability >= commit_probability in commit_after consecutive evaluations; a committed
  // class changes only to one with probability >= revise_probability in revise_after
  // consecutive evaluations. Classes under candidate_min_probability are not candidates.
  double commit_probability = NAN;
  int commit_after = -1;
  double revise_probability = NAN;
  int revise_after = -1;
  double candidate_min_probability = NAN;
  // Applied: a joint braked while undetermined is released at zero command (power on) once the
  // arm has been at rest (every |dq| < rest_speed) for release_after_s, and braked again when it
  // travels more than watch_travel (rad, per joint) from where it was released: only an actuator
  // that delivers torque it was not asked for (a ramp) moves it then. false: it stays braked.
  bool release_watch = false;
  double release_after_s = NAN;
  double rest_speed = NAN;
  std::array<double, kMaxJoints> watch_travel{NAN, NAN, NAN, NAN, NAN, NAN, NAN};
  double stop_time_s = NAN;  // the controller's, to know when the arm is at rest
  // The model's Coulomb smoothing speed v_s (0: sgn) and the slowest ramp of interest: a released
  // joint at rest shows no torque below f_s (friction takes it), only motion: a ramp of slope
  // ramp_min_slope from the detection on creeps at v_s atanh(tau / f_s) under the model's
  // friction (with sgn friction it moves once tau > f_s). Free-swinging is committed when the
  // joint has stayed still longer than such a ramp would need to travel watch_travel.
  double coulomb_smoothing = NAN;
  double ramp_min_slope = NAN;
  // The release probe (with release_watch): the braked joint is first commanded
  // release_probe_fs x f_s (the model's), towards q = 0, and braked again when it travels
  // watch_travel: the way it was pushed, it is braked for release_after_s and released at zero
  // command (moves: ramp; still: saturated); the other way, ramp. Still for as long as an
  // actuator clamped at release_probe_min_fs x f_s would need to move it watch_travel under the
  // model's friction (creeping at v_s atanh(release_probe_min_fs); with sgn friction, where a
  // clamp under f_s cannot move it, accelerating at (r - 1) f_s / M_ii, r the larger of
  // release_probe_min_fs and midway between 1 and release_probe_fs), plus 0.5 s: the
  // zero-command watch.
  // release_probe_fs 0: no probe, the zero-command watch at once.
  double release_probe_fs = NAN;
  double release_probe_min_fs = NAN;
  ClassifierParams classifier;
  // Indexed by FaultClass.
  std::array<ResponseRule, kFaultClassCount> rules{};
  // For the derate: trajectory amplitude and frequency, and the model's friction and inertia.
  double amplitude = NAN, frequency = NAN;
};

struct Diagnosis {
  int joint = 0;  // 0-based
  FaultClass cls = FaultClass::kNone;
  int64_t k = 0;
  double t = 0.0;
  ClassFit fit;
  // A committed diagnosis names one class; an undetermined one lists fit.candidates.
  [[nodiscard]] bool committed() const {
    return cls != FaultClass::kNone && cls != FaultClass::kUndetermined;
  }
};

struct Response {
  int joint = -1;  // 0-based; -1: the whole arm
  Action action = Action::kNone;
  int64_t k = 0;          // decided at
  int64_t apply_step = 0; // in force from
  double t = 0.0;
  bool applied = false;
  double time_scale = 1.0;  // derate target
  // Taken before the class was committed: the response safe for every class still possible.
  bool provisional = false;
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

  // A service stopped answering (heartbeat or stream silent): raises a critical alert naming it and
  // a safe stop (every joint braked) in force from step k + L, in every mode (apply_responses
  // concerns fault responses, not the safety of the system). The recorder's loss stops nothing: a
  // warning says the run is no longer recorded. `k` is the last step the supervisor processed.
  // Allocates (an alert's text).
  const SupervisorStep& service_lost(const std::string& service, const std::string& why,
                                     int64_t k, double t);
  // A lost service answers again: an info alert (the arm stays as it is).
  const SupervisorStep& service_recovered(const std::string& service, const std::string& why,
                                          int64_t k, double t);
  // Whether losing `service` stops the arm (every service but the recorder).
  [[nodiscard]] static bool stops_the_arm(const std::string& service);

  [[nodiscard]] const std::vector<Diagnosis>& diagnoses() const { return diagnoses_; }
  [[nodiscard]] const std::vector<Response>& responses() const { return responses_; }
  [[nodiscard]] const std::vector<Alert>& alerts() const { return alerts_; }
  [[nodiscard]] FaultClass current_class(int joint) const { return current_[joint].cls; }
  [[nodiscard]] const AccommodationCommand& command() const { return cmd_; }
  [[nodiscard]] SupervisorRecord record() const { return {diagnoses_, responses_, alerts_}; }

 private:
  static std::string what_is_lost(const std::string& service);
  void raise(Severity sev, int joint, FaultClass cls, int64_t k, double t, std::string text,
             Action response, bool applied);
  void respond(int joint, FaultClass cls, const ClassFit& fit, const JointSample& s);
  void decide(int joint, const ClassFit& fit, const JointSample& s);
  void commit(int joint, FaultClass cls, const ClassFit& fit, const JointSample& s, bool changed);
  void provisional(int joint, const ClassFit& fit, const JointSample& s);
  // Appends a Response in force from k + L with next's time scale.
  const Response& record_response(int joint, Action action, int64_t k, double t, bool applied,
                                  const AccommodationCommand& next, bool provisional);
  void watch(int joint, const JointSample& s);
  void issue(const AccommodationCommand& next, int64_t k);
  [[nodiscard]] std::string candidates_text(const ClassFit& fit) const;
  [[nodiscard]] double derate_scale(int joint, double tau_max) const;

  const RobotModel& model_;
  SupervisorParams p_;
  int n_;
  Classifier classifier_;
  std::vector<Diagnosis> current_;
  std::vector<FaultClass> pending_;
  std::vector<int> pending_count_;
  std::vector<bool> frozen_;
  std::vector<int64_t> first_eval_k_;
  std::vector<bool> provisional_taken_;
  std::vector<uint32_t> candidate_set_;  // bit c: class c is a candidate
  // The active tests of a braked, undetermined joint (see watch()).
  enum class WatchPhase : uint8_t { kOff, kProbe, kConfirmWait, kConfirm, kZero };
  // (kOff from the response to its verdict on; a probed joint's torque is in cmd_.probe_torque.)
  std::vector<WatchPhase> phase_;
  std::vector<double> q_released_;
  std::vector<int64_t> until_k_;      // the phase's verdict if the joint is still at this step
  bool safe_stopped_ = false;         // a lost service stopped the arm: final
  void release(int joint, const JointSample& s, WatchPhase phase);
  int64_t brake_again(int joint, const JointSample& s);
  [[nodiscard]] int64_t probe_steps(int joint, const JointSample& s) const;
  [[nodiscard]] int64_t creep_step(int joint, int64_t from_k) const;
  std::vector<ClassFit> last_fit_;
  int64_t stop_from_ = -1;  // step from which a stop is in force, or -1
  int64_t rest_since_ = -1;  // step from which every joint has been at rest under the stop
  std::vector<Diagnosis> diagnoses_;
  std::vector<Response> responses_;
  std::vector<Alert> alerts_;
  AccommodationCommand cmd_;
  uint64_t next_alert_id_ = 1;
  SupervisorStep out_;
};

}  // namespace rfdi
