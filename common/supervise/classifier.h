// Names the fault class of each detected joint from its signature, with the probability of
// every class still possible.
//
// Per joint, from the estimated delivered torque tau^_act = tau - zeta^_tau over a window that
// starts settle_s after the joint's detection, each class is a model of tau^_act:
//   free-swinging  tau^_act = 0                      no parameter
//   ramp           tau^_act = gamma (t - T)          the least-squares line (2 parameters) or the
//                                                    ray from the detection (1); resolved when
//                                                    its slope stands ramp_min_t_stat standard
//                                                    errors from 0, rises by abs_tolerance, is
//                                                    no steeper than ramp_max_slope and the line
//                                                    passes near zero by the detection
//   saturated      tau^_act = clamp(tau, +-tau_max)  exact 1-D least squares in tau_max; needs
//                                                    tau_max > abs_tolerance and |tau| above it
//                                                    for saturation_min_fraction of the window
//   locked         the encoder stays within locked_max_travel from the detection on, and either
//                  the joint was moving faster than locked_onset_speed before it froze (it
//                  stopped dead: decided after min_window_s), or over locked_min_window_s it was
//                  held against creep (below), or, over locked_min_window_s, the speed stays
//                  under locked_max_speed while tau varies and the joint takes more torque than
//                  the tolerance
// The three torque models compete by BIC (penalty bic_penalty per parameter) over an effective
// sample size that discounts the residuals' autocorrelation. If even the best leaves a residual
// RMS over the tolerance, max(abs_tolerance, rel_tolerance RMS(tau), noise_floor), for a window
// of at least locked_min_window_s, the class is unknown.
//
// Why statistics and not a fixed tolerance: a faulty joint usually stalls on Coulomb friction,
// and a velocity estimate that dithers around zero then puts ~0.5 N*m of noise on joint 1's
// signature; only long windows resolve a 0.05 N*m/s ramp.
//
// Candidates (ClassFit::candidates): the posterior of each class from the BIC scores, with two
// corrections for what a window cannot yet show: a ramp whose slope is not resolved keeps the
// probability that a ramp of |slope| >= ramp_min_slope has (exp(-z^2/2) relative to
// free-swinging, z the distance of that slope from the ray's fit in effective standard errors),
// and is excluded only once |slope| + ramp_exclusion_z se lies below ramp_min_slope; a
// saturation seen on one side of the torque only does not lead a resolved ramp. `cls` is the most
// probable class; of equally probable ones the one whose response is the most cautious (see
// tie_rank()); `confidence` is its probability.
//
// Friction correction: a true friction unlike the model's (a worn or cold joint) shows in the
// signature as a torque that follows the motion, in a fault's window as much as before it, and
// biases the slope and the clamp level it is fitted with. Before a joint's detection, with the
// observer running, the signature is the model's error alone: its least-squares multiple c of
// the model's friction at the measured speed, c = sum(F zeta^) / sum(F^2) (F's Coulomb term taken
// as 0 below locked_max_speed, where the velocity estimate's sign is noise), is fixed at the
// detection if it stands friction_min_t_stat standard errors from 0 (the residual's lag-1
// autocorrelation discounting the sample count). The reported slope and tau_max are then fitted
// again (refine()) on the delivered torque tau - zeta^ + c F, in the model the decision chose.
// The class decision itself stays on tau - zeta^, so the correction never changes which classes
// are possible, nor the responses that follow from them. Otherwise, and without the observer
// running before the detection, c = 0.
//
// The stop test: a joint with no actuator torque is slowed by bounded torques (friction, the
// coupling), so its speed falls continuously: under a deceleration a, from speed v it needs
// v^2 / (2 a) to stop. A lock stops it within a step. At the detection, the encoder's full-rate
// history (kFastHistory steps) is walked back to where the joint froze (came within the travel
// limit of where it is), and a parabola is fitted to the kStopFit steps before: its speed v and
// deceleration a at the last of them, and the distance d from there to the frozen position. If
// even the slowest speed and the hardest deceleration the fit allows (3 standard errors) leave
// v^2 > kStopMargin 2 a (d + 3 se), the joint stopped in less than it was slowing down for: it stopped dead,
// a lock (decided after min_window_s, as one faster than locked_onset_speed before it froze).
// A free or ramp joint coasting to rest shows its deceleration in the fit and never passes it;
// nor does a joint that was at rest already.
//
// Held against creep: under the model's smoothed Coulomb friction f_s tanh(q'/v_s), a joint
// with no actuator torque that takes a torque c (the other links' coupling) below f_s does not
// stand still: it creeps at q' = v_s atanh(c / f_s), and one that takes more than f_s moves off.
// A still joint's c is its estimated delivered torque less the model's friction at its
// velocity estimate, tau - zeta^ - F(q'^), smoothed over locked_creep_smoothing_s; samples whose
// velocity estimate is over locked_max_speed add no creep (a coasting joint's c is its own
// deceleration). The creep a
// free twin would have made is integrated over the window (f_s raised by
// locked_creep_friction_margin, the ratio capped below 1: a lower bound) from where the joint
// froze, before its detection too (the encoder history, up to kHistory samples); if its range reaches
// locked_creep_travels travel limits while the encoder stayed within one, the joint is held by
// something other than friction, and only a lock does that. A ramp or saturated joint that
// stalls creeps the same way (its c includes its actuator's torque), so the test also tells a
// lock from them. Where both links rest, c is about 0 and nothing creeps: the test stays silent
// and the true tie's rule decides (see tie_rank()).
//
// Samples are kept every `decimation` steps in a preallocated ring; evaluate() allocates nothing.
// The fits are incremental: add() keeps the window's running sums (the line, the ray and the
// residuals' lag-1 products, expanded into sums of raw products) and its samples sorted by |tau|
// for the saturation fit, so evaluate() costs one pass over the sorted samples instead of sorts
// and passes per fit. The sums are recomputed from the samples each time the ring turns over, so
// the rounding of the running subtractions never builds up. The window's travel and top speed
// come from monotone queues, the saturation fit's scan stops where no later clamp level can do
// better. evaluate_batch() is the direct fit
// the incremental one is checked against (tests/unit/classifier_test.cc): the same results to
// rounding.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string_view>
#include <vector>

#include "common/util/types.h"

namespace rfdi {

// kUndetermined: a fault is there, but the evidence does not yet single out one class; the
// diagnosis then lists the classes still possible (ClassFit::candidates). Values are fixed: the
// wire (idl/rfdi.idl) and the configuration map them by explicit tables.
enum class FaultClass : uint8_t { kNone, kFreeSwinging, kLocked, kRamp, kSaturated, kUnknown,
                                  kUndetermined };
inline constexpr int kFaultClassCount = 7;
[[nodiscard]] std::string_view fault_class_name(FaultClass c);
// The rank of a class in a true tie: higher wins. The order is that of the responses' caution:
// ramp (cut the actuator, brake, stop) > free-swinging (brake, stop) > unknown (stop) > locked
// (continue on the others) > saturated (derate).
[[nodiscard]] int tie_rank(FaultClass c);
// The four fault classes a diagnosis can commit to, in the order of their enum values.
inline constexpr std::array<FaultClass, 4> kFaultClasses{
    FaultClass::kFreeSwinging, FaultClass::kLocked, FaultClass::kRamp, FaultClass::kSaturated};
// Probability of each class, indexed by FaultClass; only the four fault classes are ever > 0.
using ClassProbabilities = std::array<double, kFaultClassCount>;

// No defaults: unset (NaN, -1) until the configuration sets it (rfdi::default_params()).
struct ClassifierParams {
  double dt = NAN;
  double settle_s = NAN;
  double min_window_s = NAN;
  double max_window_s = NAN;
  int decimation = -1;
  double abs_tolerance = NAN;
  // Per joint, N*m: the tolerance never goes below this floor, the torque noise a still joint's
  // velocity estimate makes through the model's Coulomb friction (set by the configuration).
  std::array<double, kMaxJoints> noise_floor{NAN, NAN, NAN, NAN, NAN, NAN, NAN};
  double rel_tolerance = NAN;
  double ramp_min_t_stat = NAN;
  double saturation_min_fraction = NAN;
  double locked_max_speed = NAN;
  double locked_min_tau_std = NAN;
  // Per joint, rad: derived from the sensors by the configuration (quantum and noise).
  std::array<double, kMaxJoints> locked_max_travel{NAN, NAN, NAN, NAN, NAN, NAN, NAN};
  // Per joint, rad/s: a joint faster than this just before its detection that then stays still
  // has stopped dead (locked, decided after min_window_s instead of locked_min_window_s). The
  // configuration sets it to the speed from which a free joint, braked by its Coulomb friction
  // alone, would coast eight times the travel limit: sqrt(16 travel f_s / min M_ii). (The velocity
  // estimate at the detection lags the joint's true speed: the margin covers it.)
  std::array<double, kMaxJoints> locked_onset_speed{NAN, NAN, NAN, NAN, NAN, NAN, NAN};
  double locked_min_window_s = NAN;
  double bic_penalty = NAN;
  // Candidates (see evaluate()): the slowest ramp of interest, N*m/s. A window whose slope
  // interval |b| +- ramp_exclusion_z se_b lies wholly below it excludes the ramp; until then a
  // ramp that started near zero torque cannot be told from a free-swinging joint.
  double ramp_min_slope = NAN;
  double ramp_exclusion_z = NAN;
  // A resolved ramp's line must be near zero at the detection (see evaluate()), s.
  double ramp_max_onset_lead_s = NAN;
  // The fastest ramp of interest, N*m/s: a short window's steep line is not taken for one.
  double ramp_max_slope = NAN;
  // Per joint, the model's friction F(q') = F_d q' + F_s sgn(q') (N*m s/rad, N*m; set by the
  // configuration from the model), for the friction correction (see Classifier).
  std::array<double, kMaxJoints> friction_viscous{NAN, NAN, NAN, NAN, NAN, NAN, NAN};
  std::array<double, kMaxJoints> friction_coulomb{NAN, NAN, NAN, NAN, NAN, NAN, NAN};
  // The friction correction's fit starts this long after the first sample (the observer's own
  // start-up transient is not a friction), s.
  double friction_fit_after_s = NAN;
  double friction_min_t_stat = NAN;
  // Held against creep (see Classifier): the model's Coulomb smoothing speed, rad/s (0: sgn
  // friction, and the test never fires); the travel limits a free joint's creep must reach; the
  // torque's smoothing, s; the margin on f_s.
  double coulomb_smoothing = NAN;
  double locked_creep_travels = NAN;
  double locked_creep_smoothing_s = NAN;
  double locked_creep_friction_margin = NAN;
  // Per joint, rad: the standard deviation of one encoder reading, its noise and its rounding
  // (set by the configuration from the sensors; 0 for ideal ones).
  std::array<double, kMaxJoints> position_noise{NAN, NAN, NAN, NAN, NAN, NAN, NAN};
};

// The outcome of one evaluation of one joint.
struct ClassFit {
  FaultClass cls = FaultClass::kNone;  // kNone: not enough data yet
  double confidence = 0.0;             // 0..1
  double slope = 0.0;                  // ramp: gamma^, N*m/s
  double ramp_start = 0.0;             // ramp: T^, s
  double tau_max = 0.0;                // saturated: tau^_max, N*m
  // Evidence, for logs and tests.
  double tolerance = 0.0, rms_free = 0.0, rms_ramp = 0.0, rms_saturated = 0.0, t_stat = 0.0;
  double window_s = 0.0;
  // The classes still possible and their probabilities (sum 1 when cls != kNone).
  ClassProbabilities candidates{};
  double n_eff = 0.0, bic_free = 0.0, bic_ramp = 0.0, bic_saturated = 0.0, travel = 0.0;
  // The range a free joint would have crept over the window, rad (see Classifier).
  double creep = 0.0;
};

class Classifier {
 public:
  Classifier(int dof, ClassifierParams params);

  // Joint i (0-based) was detected at step k: its window starts settle_s later.
  // Its speed just before it stopped (if it has) is read from the encoder's recent history.
  void on_detection(int joint, int64_t k, double q, double dq);
  // Sample k: tau over [k-1, k], the signature zeta^_tau at k (used only if signature_active),
  // the measured position and velocity. Call it every step, before any detection too: the
  // recent positions tell how fast a joint was moving before it stopped.
  void add(int64_t k, const Vec& tau, const Vec& zeta_tau, const Vec& q, const Vec& dq,
           bool signature_active = true);
  // The speed, rad/s, of joint i over the last samples before its position froze at its
  // detection (the encoder's, not the lagging velocity estimate); its |dq| if it had not frozen.
  [[nodiscard]] double speed_before_stop(int joint) const { return speed_before_stop_[joint]; }
  // Time of joint i's detection, s (0 before it).
  [[nodiscard]] double detection_time(int joint) const { return t_detection_[joint]; }
  // The friction correction's multiple c of joint i (0 until its detection; see above).
  [[nodiscard]] double friction_scale(int joint) const { return friction_scale_[joint]; }
  static constexpr int kHistory = 64;  // decimated samples of every joint's position
  static constexpr int kFastHistory = 1024;  // steps of every joint's position, at full rate
  static constexpr int kStopFit = 20;        // steps the stop test's parabola is fitted to
  static constexpr int kStopMinFrozen = 5;   // steps a joint must have been frozen
  // The stop test asks for a stop this many times shorter than the deceleration allows: a
  // fault's onset within the fitted steps (a healthy joint's acceleration, then a free one's
  // deceleration) makes the fit see a gentler one (README "Diagnosis across the fault space":
  // the standard sweep with 3 and with 2).
  static constexpr double kStopMargin = 2.0;
  // Whether joint i passed the stop test at its detection (see above).
  [[nodiscard]] bool stop_test(int joint) const { return stopped_fast_[joint]; }
  // Tests every class on joint i's window. No allocation.
  [[nodiscard]] ClassFit evaluate(int joint);
  // The same from a direct pass over the window per fit (the reference for evaluate()).
  [[nodiscard]] ClassFit evaluate_batch(int joint);
  [[nodiscard]] bool armed(int joint) const { return start_k_[joint] >= 0; }
  // Samples of joint i are not taken while it is paused (braked: its signature then shows the
  // brake, not the actuator), and resume `settle_s` after resume(). The window keeps its samples.
  void pause(int joint) { paused_[joint] = true; }
  void resume(int joint, int64_t k);
  [[nodiscard]] bool paused(int joint) const { return paused_[joint]; }
  // Steps from a detection to its joint's first possible evaluation (settle, min window, a sample).
  [[nodiscard]] int64_t first_evaluation_step() const;

 private:
  // Running sums over the window, u = t - t_detection, a = tau - zeta_tau (the delivered torque).
  // lag_*: over consecutive samples (j - 1, j): a_j a_{j-1}, u_j a_{j-1}, a_j u_{j-1}, u_j u_{j-1}.
  struct Sums {
    double u = 0, uu = 0, a = 0, aa = 0, ua = 0, tau = 0, tau2 = 0;
    double lag_aa = 0, lag_ua = 0, lag_au = 0, lag_uu = 0;
  };
  // A sample in the saturation fit's order: |tau| and sgn(tau) a.
  struct SortedSample {
    double abs_tau, sa;
  };
  // The slots of a window's running maximum of one value, oldest first and their values
  // decreasing: the front is the window's maximum. Amortised O(1) a sample.
  struct MonoQueue {
    std::vector<int> slots;
    int head = 0, size = 0;
  };
  struct Ring {
    std::vector<double> t, tau, act, dq, q;
    std::vector<double> creep;  // the free twin's creep position, rad, cumulative (see above)
    int head = 0, size = 0;
    Sums sums;
    std::vector<SortedSample> sorted;  // the window's samples by |tau|, size entries
    MonoQueue q_max, q_min, dq_max;    // of q, -q and |dq|
    MonoQueue creep_max, creep_min;
    double c_smooth = 0, creep_pos = 0;  // the smoothed torque and the twin's position now
                                         // (from where the joint froze, before its detection)
    bool c_fresh = true;                 // c_smooth starts at the next sample
  };
  // What evaluate() decides from, by either fit.
  struct Stats {
    int n = 0;
    double window_s = 0, t_end = 0, rms_tau = 0, tau_std = 0, rms_free = 0, max_dq = 0;
    double t_mean = 0, act_mean = 0, stt = 0, b = 0, sres = 0, lag1 = 0;
    double srr = 0, g_ray = 0, sres_ray = 0;
    double best_cost = 0, best_m = 0;
    int over = 0, over_pos = 0, over_neg = 0;
    double q_min = 0, q_max = 0;
    double creep_range = 0;
  };
  [[nodiscard]] ClassFit decide(int joint, const Stats& st) const;
  // The committed class's parameter on the friction-corrected delivered torque (see above).
  void refine(int joint, ClassFit& fit) const;
  void add_to_sums(int joint, int slot, int prev_slot);
  void remove_from_sums(int joint, int slot, int next_slot);
  void rebuild_sums(int joint);
  // Over the window's samples in order, as (first, last) index ranges of the ring's arrays.
  template <typename F>
  void for_each_segment(const Ring& r, F f) const;
  // The counts above best_m + abs_tolerance (one pass over tau).
  void count_over(int joint, Stats& st) const;
  template <typename Key>
  void mono_push(MonoQueue& m, int slot, Key key) const;
  void mono_pop(MonoQueue& m, int slot) const;
  ClassifierParams p_;
  int n_, capacity_;
  std::vector<Ring> ring_;
  std::vector<int64_t> start_k_;
  std::vector<double> q_at_detection_;
  std::vector<double> speed_before_stop_;
  std::vector<double> t_detection_;
  std::vector<std::array<double, kHistory>> history_;  // positions, ring
  // The free twin's creep speed at each history sample (0 where the signature was not active),
  // and the torque's smoothing before the detection; at the detection, the range the twin crept
  // over the stretch the joint had already been still (relative to its position then).
  std::vector<std::array<double, kHistory>> creep_history_;
  std::vector<std::array<double, kFastHistory>> fast_history_;  // positions, every step
  int fast_head_ = 0, fast_size_ = 0;
  std::vector<bool> stopped_fast_;
  // The stop test (see above) at joint i's detection at position q.
  [[nodiscard]] bool stopped_faster_than_friction(int joint, double q, int frozen) const;
  std::vector<double> pre_c_smooth_, pre_creep_lo_, pre_creep_hi_;
  std::vector<bool> pre_c_fresh_;
  // The smoothed creep torque c of joint i from its newest sample (see Classifier).
  double creep_torque(int joint, double act, double dq, double& smooth, bool& fresh) const;
  int history_head_ = 0, history_size_ = 0;
  std::vector<bool> paused_;
  // The friction correction: sums over the samples before the detection, and c.
  [[nodiscard]] double model_friction(int joint, double dq) const;
  // The model's friction as the observer has it: f_d q' + f_s tanh(q' / coulomb_smoothing).
  [[nodiscard]] double smoothed_friction(int joint, double dq) const;
  // The twin's creep speed from the smoothed torque c (see Classifier), rad/s; 0 while the
  // velocity estimate dq is over locked_max_speed.
  [[nodiscard]] double creep_speed(int joint, double c, double dq) const;
  struct PreSums {
    double n = 0, fz = 0, ff = 0, zz = 0;
    double lag_zz = 0, lag_zf = 0, lag_fz = 0, lag_ff = 0;  // x_j y_{j-1}
    double z_prev = 0, f_prev = 0;
  };
  std::vector<PreSums> pre_;
  std::vector<double> friction_scale_;
  int64_t first_k_ = -1;
  std::vector<int> order_;  // workspace for the saturation fit
  std::vector<double> abs_tau_;
};

}  // namespace rfdi
