// A Monte-Carlo sweep over the fault space (`rfdi sweep`): many in-process simulations, each
// scored against the plant's truth, and the summary that compares them with the targets.
//
// Cases: a fault class (free-swinging, locked, ramp, saturated) on either joint, single or double
// (both joints at the same instant, or the second 2-5 s after the first), under one of four
// conditions (nominal, sensor noise x1.5, inertia +5 %, friction +10 % in the true plant), with
// drawn onsets, magnitudes and seeds, plus fault-free runs; every scenario is run twice, advisory
// (supervisor.apply_responses = false) and applied (true), with the same parameters. A case's
// parameters depend only on the sweep seed and its index.
//
// Everything here is deterministic and single-threaded; no function does I/O except run_case and
// peak_torques (they read the configuration files). The thread pool, progress and files are the
// command line's (services/rfdi/sweep.cc).
//
// Units: times in s unless the name says _ms, torques in N*m, slopes in N*m/s. Joints are 0-based
// here; the CSV and the summaries number them 1 and 2. Undefined figures are NaN (empty in the CSV,
// null in JSON, "–" in Markdown).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "common/config/system_params.h"
#include "common/sim/evaluator.h"

namespace rfdi {

// The sweep's robot has two joints (the configuration's wam2).
inline constexpr int kSweepJoints = 2;
// An undefined figure.
inline constexpr double kNoValue = std::numeric_limits<double>::quiet_NaN();

enum class SweepCondition : uint8_t { kNominal, kNoise, kInertiaMismatch, kFrictionMismatch };
inline constexpr int kSweepConditionCount = 4;
// "nominal", "noise_1.5x", "inertia_5pct", "friction_10pct".
[[nodiscard]] std::string_view condition_name(SweepCondition c);

enum class SweepKind : uint8_t { kFaultFree, kSingle, kSimultaneous, kStaggered };
// "fault_free", "single", "simultaneous", "staggered".
[[nodiscard]] std::string_view kind_name(SweepKind k);

// What every case is layered on: the built-in defaults, `scenario`, each of `configs`, the case's
// own settings (seed, duration, mode, condition, faults), then each of `sets` ("PATH=VALUE"), so
// `sets` can change anything for every case. The conditions scale the layered values: noise x1.5
// multiplies plant.sensors.noise_scale, the mismatches multiply plant.mismatch.*.
struct SweepBase {
  std::string scenario = "deploy/scenarios/fault_free.pbtxt";  // relative to the working directory
  std::vector<std::string> configs;
  std::vector<std::string> sets;
};

// One injected fault. At most one per joint in a case.
struct SweepFault {
  int joint = 0;
  FaultType type = FaultType::kFreeSwinging;
  double onset_s = 0.0;           // on the 1 ms grid
  double slope = 0.0;             // ramp, N*m/s (either sign)
  double tau_max = 0.0;           // saturated, N*m
  double tau_max_fraction = 0.0;  // saturated: tau_max over the joint's fault-free peak |tau|
};

struct SweepCase {
  int index = 0;  // position in the sweep; results are sorted by it
  SweepKind kind = SweepKind::kFaultFree;
  SweepCondition condition = SweepCondition::kNominal;
  bool applied = false;  // supervisor.apply_responses
  uint64_t seed = 1;     // run.seed
  double duration_s = 30.0;
  std::vector<SweepFault> faults;  // by onset; a staggered case's second fault is faults[1]
};

// Peak commanded |tau| per joint in a fault-free run, per condition (indexed by SweepCondition).
using SweepPeaks = std::array<std::array<double, kSweepJoints>, kSweepConditionCount>;

// The configuration of one case. Throws ConfigError (bad files or settings in `base`).
[[nodiscard]] SystemParams case_params(const SweepBase& base, const SweepCase& c);

// Runs one 30 s fault-free simulation per condition (advisory, run.seed 1) and returns each
// joint's peak |commanded tau|. Throws ConfigError.
[[nodiscard]] SweepPeaks peak_torques(const SweepBase& base);

// The standard sweep: per condition, 14 single faults per class and joint, 14 simultaneous and 20
// staggered doubles (classes drawn), 6 fault-free runs; each in both modes (1216 cases).
// Onsets uniform in [3, 25] s; ramp slopes log-uniform in 0.02-0.3 N*m/s, either sign; saturated
// tau_max a fraction uniform in [0.3, 0.95] of `peaks`; the staggered second fault 2-5 s after
// the first; durations last onset + 12 s, fault-free 30 s.
[[nodiscard]] std::vector<SweepCase> standard_cases(uint64_t seed, const SweepPeaks& peaks);
// The small sweep (tests): every class on both joints twice (nominal), one single fault in each
// other condition, one staggered and one simultaneous double, one fault-free run per condition;
// both modes (82 cases). Drawn as the standard sweep.
[[nodiscard]] std::vector<SweepCase> small_cases(uint64_t seed, const SweepPeaks& peaks);

// The committed diagnoses of one joint from `from_s` on (Diagnosis::committed(); an undetermined
// diagnosis neither counts as a class nor interrupts one).
struct ClassHistory {
  FaultClass first = FaultClass::kNone;  // kNone: never committed
  double t_first = kNoValue;
  FaultClass last = FaultClass::kNone;
  double t_last = kNoValue;  // when the committed class became `last` for the last time
  int changes = 0;  // committed diagnoses whose class differs from the previous committed one
  ClassFit fit;     // of the last committed diagnosis
};
[[nodiscard]] ClassHistory class_history(const std::vector<Diagnosis>& diagnoses, int joint,
                                         double from_s);

// Per-step measurements of one case from the plant's truth and the detector. A step at time t is
// at or after an onset when t >= onset - dt/2.
class CaseMeter {
 public:
  struct Joint {
    double t_detect = kNoValue;           // first detection at or after the joint's onset
    double t_exceed = kNoValue;           // first step from the onset on with |true zeta| > mu
    double t_exceed_filtered = kNoValue;  // ... with gain * |true zeta| > mu
    double t_held = kNoValue;             // first step from the detection on with the joint held
    bool moving_at_onset = false;         // |true dq| > 0.05 rad/s at the onset step
    bool held_at_onset = false;
  };
  static constexpr double kMovingSpeed = 0.05;  // rad/s

  // `mu`: the detector's thresholds per joint; `gain`: its residual filter's steady-state gain
  // alpha / beta (a constant zeta makes eps = gain * zeta), for t_exceed_filtered. Throws
  // std::invalid_argument on a fault on no joint (0 .. mu.size() - 1) or two faults on one.
  CaseMeter(std::vector<SweepFault> faults, const Vec& mu, double gain, double dt);
  void add(double t, const PlantTruth& truth, const DetectorResult& det, const TorqueCommand& cmd);

  [[nodiscard]] const Joint& joint(int i) const { return joints_[i]; }
  // Detections on a joint without an active fault while another joint has one.
  [[nodiscard]] int isolation_errors() const { return isolation_errors_; }
  // Detections on a joint without an active fault while no joint has one.
  [[nodiscard]] int false_alarms() const { return false_alarms_; }
  // The largest |eps_i| / mu_i over the steps at which no joint had an active fault, and how
  // how long they lasted, s: how much of its threshold the fault-free residual used.
  [[nodiscard]] const std::array<double, kMaxJoints>& fault_free_peak() const { return peak_; }
  [[nodiscard]] double fault_free_s() const { return fault_free_steps_ * 2 * half_dt_; }

 private:
  [[nodiscard]] bool active(int joint, double t) const;
  std::vector<SweepFault> faults_;
  Vec mu_;
  double gain_, half_dt_;
  std::array<Joint, kMaxJoints> joints_{};
  std::array<int, kMaxJoints> fault_of_{};  // index into faults_, -1 if none
  std::array<bool, kMaxJoints> seen_onset_{};
  int isolation_errors_ = 0, false_alarms_ = 0;
  std::array<double, kMaxJoints> peak_{};
  int64_t fault_free_steps_ = 0;
};

// What one case measured on one joint; meaningful only when `faulty`.
struct JointResult {
  bool faulty = false;
  // The fault ever made alpha |zeta| / beta exceed mu (without that no detector could see it:
  // e.g. a saturation that never bites, a fault on a joint held at rest).
  bool detectable = false;
  SweepFault fault;
  bool second = false;  // the later fault of a staggered double
  bool moving_at_onset = false, held_at_onset = false;
  bool detected = false;
  double t_detect_s = kNoValue;
  double delay_ms = kNoValue;                  // detection - onset
  double delay_mu_ms = kNoValue;               // detection - first |true zeta| > mu after the onset
  double delay_mu_filtered_ms = kNoValue;      // detection - first alpha/beta |true zeta| > mu
  FaultClass first_class = FaultClass::kNone;  // first committed, kNone if never
  double t_first_s = kNoValue;
  FaultClass final_class = FaultClass::kNone;  // last committed, kNone if never
  int class_changes = 0;
  double time_to_final_ms = kNoValue;  // detection -> the final class committed for the last time
  // Ramp: fitted slope; saturated: fitted tau_max; from the final committed diagnosis if it names
  // the true class. Relative error |fit - true| / |true|.
  double fit = kNoValue, fit_rel_error = kNoValue;
  // sqrt(sum_err2 / samples) / sqrt(sum_fault2 / samples) of the evaluator's window.
  double ident_rel_rms = kNoValue;
  double safe_ms = kNoValue;  // applied: detection -> the joint held (lock or brake)
  // Locked: how far the joint's true position moved from its onset on in the same case with this
  // fault free-swinging instead (the counterfactual run), rad. When that stays within one encoder
  // count the two faults leave the same measurements (the joint still, the same commands), so no
  // diagnosis can tell them apart: a true tie, which the tie rule (tie_rank) gives to
  // free-swinging. `true_tie` then counts free-swinging as right too.
  double free_travel = kNoValue;
  bool true_tie = false;
  // The class given, or, in a true tie, the tie rule's class.
  [[nodiscard]] bool final_right() const;
  [[nodiscard]] bool first_right() const;
};

struct CaseResult {
  int index = 0;
  std::array<JointResult, kSweepJoints> joints{};
  int isolation_errors = 0, false_alarms = 0;
  // CaseMeter::fault_free_peak and fault_free_s.
  std::array<double, kSweepJoints> fault_free_peak{};
  double fault_free_s = 0.0;
  int64_t steps = 0;
  double wall_s = 0.0;
};

// Runs one case, and for each locked joint its free-swinging twin (JointResult::free_travel;
// reads the configuration files). Throws ConfigError (bad base) and
// std::invalid_argument (parameters the simulation rejects).
[[nodiscard]] CaseResult run_case(const SweepBase& base, const SweepCase& c);
// The result from a case's measurements and the supervisor's and evaluator's records (run_case's
// last step; for tests).
[[nodiscard]] CaseResult make_result(const SweepCase& c, const CaseMeter& meter,
                                     const std::vector<Diagnosis>& diagnoses,
                                     const std::vector<IdentificationRecord>& identification);

// Linear interpolation between order statistics (p in [0, 1]); NaN for no values.
[[nodiscard]] double percentile(std::vector<double> values, double p);

// Confusion matrix columns: the four fault classes, unknown, none (never committed).
inline constexpr int kConfusionColumns = 6;
using Confusion = std::array<std::array<int, kConfusionColumns>, 4>;  // [true class][column]
[[nodiscard]] int confusion_column(FaultClass c);
[[nodiscard]] int fault_type_index(FaultType t);  // row: the enum order of FaultType

struct Quantiles {
  double p50 = kNoValue, p90 = kNoValue;
  int n = 0;
};

struct ClassStats {
  int joints = 0;
  Quantiles delay_ms, delay_mu_ms, delay_mu_filtered_ms, time_to_final_ms, ident_rel_rms;
  // Applied, free-swinging and locked only: joints, and those held within 100 ms of their
  // detection or already held at their onset (braked by an earlier response).
  int safe_candidates = 0, safe_within_100ms = 0;
};

// The figures of a set of cases (one mode, one or every condition).
struct SweepStats {
  // faulty_joints: those whose fault was ever detectable (JointResult::detectable); the rates
  // are over them. undetectable_joints: the others, counted apart.
  int runs = 0, fault_free_runs = 0, faulty_joints = 0, undetectable_joints = 0;
  Confusion final_confusion{}, first_confusion{};
  int final_right = 0, first_right = 0;
  // Detectable locked joints that were true ties (JointResult::true_tie), and how many of them
  // ended free-swinging, the tie rule's class (counted right).
  int true_ties = 0, true_ties_free_swinging = 0;
  double changes_mean = kNoValue;
  int changes_max = 0;
  std::array<ClassStats, 4> by_class{};  // by FaultType
  Quantiles slope_rel_error, tau_max_rel_error;
  int isolation_errors = 0, false_alarms = 0, fault_free_false_alarms = 0;
  // The largest fault-free |eps_i| / mu_i of all runs, and the fault-free time it covers.
  std::array<double, kSweepJoints> fault_free_peak{};
  double fault_free_s = 0.0;
  // Staggered doubles: second faults, those moving at their onset, and of those the ones detected
  // whose final class is right.
  int staggered_seconds = 0, staggered_moving = 0, staggered_moving_classed = 0;
  double wall_s = 0.0;
  [[nodiscard]] double final_right_pct() const;
  [[nodiscard]] double first_right_pct() const;
};

struct SweepTarget {
  std::string id;           // e.g. "advisory.final_class_right"
  std::string description;  // what is compared with what
  double value = kNoValue;
  double limit = 0.0;
  bool at_most = false;  // met when value <= limit, else value >= limit
  bool met = false;      // NaN (no data) is missed, except a target on no case ("whenever")
  std::string figure;    // the value as shown, with its counts
};

struct SweepSummary {
  std::array<SweepStats, 2> modes{};  // [0] advisory, [1] applied
  std::array<std::array<SweepStats, kSweepConditionCount>, 2> by_condition{};
  std::vector<SweepTarget> targets;
  // The target named `id`, or nullptr.
  [[nodiscard]] const SweepTarget* target(const std::string& id) const;
};

// The figures per mode and condition, and the targets, on the advisory runs unless named applied:
// final class right >= 99 %, first committed class right >= 97 %, committed class changes <= 0.2
// per faulty joint, no isolation error, no false alarm; applied: final class right >= 95 %, every
// free-swinging or locked joint safe within 100 ms, every staggered second fault moving at its
// onset detected and classed; detection delay after |zeta| > mu p50 <= 20 ms and p90 <= 100 ms
// for free-swinging, locked and saturated; ramp slope and tau_max relative error p90 <= 5 %;
// identification relative RMS error p90 <= 0.05 per class.
// Throws std::invalid_argument if the two vectors differ in size or order.
[[nodiscard]] SweepSummary summarize(const std::vector<SweepCase>& cases,
                                     const std::vector<CaseResult>& results);

// What the summaries' header says about the sweep.
struct SweepInfo {
  std::string command, label, cases;  // label: e.g. the git commit; may be empty
  uint64_t seed = 1;
  int jobs = 1;
  double wall_s = 0.0;
};

// One row per case; `wall_time` false leaves the wall-time column out (to compare runs).
[[nodiscard]] std::string cases_csv(const std::vector<SweepCase>& cases,
                                    const std::vector<CaseResult>& results, bool wall_time = true);
[[nodiscard]] std::string summary_json(const SweepSummary& s, const SweepInfo& info);
[[nodiscard]] std::string summary_markdown(const SweepSummary& s, const SweepInfo& info);

}  // namespace rfdi
