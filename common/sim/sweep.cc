#include "common/sim/sweep.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "common/config/config.h"
#include "common/sim/simulation.h"

namespace rfdi {
namespace {

using Json = nlohmann::ordered_json;

constexpr std::array<FaultType, 4> kTypes{FaultType::kFreeSwinging, FaultType::kLocked,
                                          FaultType::kRamp, FaultType::kSaturated};
constexpr std::array<SweepCondition, kSweepConditionCount> kConditions{
    SweepCondition::kNominal, SweepCondition::kNoise, SweepCondition::kInertiaMismatch,
    SweepCondition::kFrictionMismatch};
constexpr const char* kColumnNames[kConfusionColumns] = {"free_swinging", "locked",  "ramp",
                                                         "saturated",     "unknown", "none"};
constexpr double kFaultFreeDuration = 30.0, kAfterLastOnset = 12.0;

// Onsets and durations fall on the 1 ms grid of the simulation.
double on_grid(double t) { return std::round(t * 1e3) / 1e3; }

// SplitMix64: the draws of scenario `s` of the sweep with seed `seed`, the same on every platform.
class Draws {
 public:
  Draws(uint64_t seed, uint64_t scenario) : x_(mix(mix(seed) ^ (scenario * 0xD6E8FEB86659FD93u))) {}
  uint64_t next() { return mix(x_ += 0x9E3779B97F4A7C15u); }
  double uniform(double a, double b) { return a + (b - a) * (next() >> 11) * 0x1.0p-53; }
  double onset(double a, double b) { return on_grid(uniform(a, b)); }
  FaultType type() { return kTypes[next() % kTypes.size()]; }

 private:
  static uint64_t mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
  }
  uint64_t x_;
};

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

FaultClass class_of(FaultType t) {
  switch (t) {
    case FaultType::kFreeSwinging: return FaultClass::kFreeSwinging;
    case FaultType::kLocked: return FaultClass::kLocked;
    case FaultType::kRamp: return FaultClass::kRamp;
    case FaultType::kSaturated: return FaultClass::kSaturated;
  }
  return FaultClass::kUnknown;
}

// Builds scenarios and appends each as an advisory and an applied case.
class Generator {
 public:
  Generator(uint64_t seed, const SweepPeaks& peaks) : seed_(seed), peaks_(peaks) {}

  void fault_free(SweepCondition cond) {
    Draws d = draws();
    push(SweepKind::kFaultFree, cond, d, {}, kFaultFreeDuration);
  }
  void single(SweepCondition cond, int joint, FaultType type) {
    Draws d = draws();
    const double onset = d.onset(3.0, 25.0);
    push(SweepKind::kSingle, cond, d, {fault(d, cond, joint, type, onset)}, onset);
  }
  void simultaneous(SweepCondition cond) {
    Draws d = draws();
    const double onset = d.onset(3.0, 25.0);
    const FaultType t1 = d.type(), t2 = d.type();
    push(SweepKind::kSimultaneous, cond, d,
         {fault(d, cond, 0, t1, onset), fault(d, cond, 1, t2, onset)}, onset);
  }
  void staggered(SweepCondition cond) {
    Draws d = draws();
    const int first = static_cast<int>(d.next() % 2);
    const double onset1 = d.onset(3.0, 25.0);
    const double onset2 = on_grid(onset1 + d.onset(2.0, 5.0));
    const FaultType t1 = d.type(), t2 = d.type();
    push(SweepKind::kStaggered, cond, d,
         {fault(d, cond, first, t1, onset1), fault(d, cond, 1 - first, t2, onset2)}, onset2);
  }
  std::vector<SweepCase> take() { return std::move(cases_); }

 private:
  Draws draws() const { return Draws(seed_, cases_.size() / 2); }

  SweepFault fault(Draws& d, SweepCondition cond, int joint, FaultType type, double onset) const {
    SweepFault f;
    f.joint = joint;
    f.type = type;
    f.onset_s = onset;
    if (type == FaultType::kRamp) {
      const double mag = std::exp(d.uniform(std::log(0.02), std::log(0.3)));
      f.slope = d.next() % 2 ? mag : -mag;
    } else if (type == FaultType::kSaturated) {
      f.tau_max_fraction = d.uniform(0.3, 0.95);
      f.tau_max = f.tau_max_fraction * peaks_[static_cast<int>(cond)][joint];
    }
    return f;
  }

  void push(SweepKind kind, SweepCondition cond, Draws& d, std::vector<SweepFault> faults,
            double last_onset) {
    SweepCase c;
    c.kind = kind;
    c.condition = cond;
    c.seed = 1 + d.next() % 1000000000u;
    c.duration_s = faults.empty() ? kFaultFreeDuration : on_grid(last_onset + kAfterLastOnset);
    c.faults = std::move(faults);
    for (bool applied : {false, true}) {
      c.index = static_cast<int>(cases_.size());
      c.applied = applied;
      cases_.push_back(c);
    }
  }

  uint64_t seed_;
  const SweepPeaks& peaks_;
  std::vector<SweepCase> cases_;
};

// Accumulates SweepStats; the quantiles at the end.
struct Acc {
  SweepStats s;
  // [type][delay, after mu, after filtered mu, time to final, identification]
  std::array<std::array<std::vector<double>, 5>, 4> by_class;
  std::vector<double> slope_err, tau_err;
  double changes_sum = 0;

  void add(const SweepCase& c, const CaseResult& r) {
    ++s.runs;
    s.wall_s += r.wall_s;
    s.isolation_errors += r.isolation_errors;
    s.false_alarms += r.false_alarms;
    if (c.kind == SweepKind::kFaultFree) {
      ++s.fault_free_runs;
      s.fault_free_false_alarms += r.false_alarms;
    }
    for (int i = 0; i < kSweepJoints; ++i) {
      s.fault_free_peak[i] = std::max(s.fault_free_peak[i], r.fault_free_peak[i]);
    }
    s.fault_free_s += r.fault_free_s;
    for (const JointResult& j : r.joints) {
      if (!j.faulty) continue;
      if (!j.detectable) {
        ++s.undetectable_joints;
        continue;
      }
      const int row = fault_type_index(j.fault.type);
      ++s.faulty_joints;
      ++s.final_confusion[row][confusion_column(j.final_class)];
      ++s.first_confusion[row][confusion_column(j.first_class)];
      s.final_right += j.final_right();
      s.first_right += j.first_right();
      s.true_ties += j.true_tie;
      s.true_ties_free_swinging += j.true_tie && j.final_class == FaultClass::kFreeSwinging;
      changes_sum += j.class_changes;
      s.changes_max = std::max(s.changes_max, j.class_changes);
      ClassStats& cs = s.by_class[row];
      ++cs.joints;
      const double figures[5] = {j.delay_ms, j.delay_mu_ms, j.delay_mu_filtered_ms,
                                 j.time_to_final_ms, j.ident_rel_rms};
      for (int k = 0; k < 5; ++k) {
        if (!std::isnan(figures[k])) by_class[row][k].push_back(figures[k]);
      }
      if (!std::isnan(j.fit_rel_error)) {
        (j.fault.type == FaultType::kRamp ? slope_err : tau_err).push_back(j.fit_rel_error);
      }
      if (c.applied &&
          (j.fault.type == FaultType::kFreeSwinging || j.fault.type == FaultType::kLocked)) {
        ++cs.safe_candidates;
        cs.safe_within_100ms += j.held_at_onset || (j.detected && j.safe_ms <= 100.0);
      }
      if (j.second) {
        ++s.staggered_seconds;
        if (j.moving_at_onset) {
          ++s.staggered_moving;
          s.staggered_moving_classed += j.detected && j.final_right();
        }
      }
    }
  }

  static Quantiles quantiles(const std::vector<double>& v) {
    return {percentile(v, 0.5), percentile(v, 0.9), static_cast<int>(v.size())};
  }

  SweepStats finish() {
    if (s.faulty_joints > 0) s.changes_mean = changes_sum / s.faulty_joints;
    for (int t = 0; t < 4; ++t) {
      ClassStats& cs = s.by_class[t];
      cs.delay_ms = quantiles(by_class[t][0]);
      cs.delay_mu_ms = quantiles(by_class[t][1]);
      cs.delay_mu_filtered_ms = quantiles(by_class[t][2]);
      cs.time_to_final_ms = quantiles(by_class[t][3]);
      cs.ident_rel_rms = quantiles(by_class[t][4]);
    }
    s.slope_rel_error = quantiles(slope_err);
    s.tau_max_rel_error = quantiles(tau_err);
    return s;
  }
};

std::string fmt(double x, const char* f = "%.3g") {
  if (std::isnan(x)) return "–";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

// A table cell: '|' escaped.
std::string cell(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

std::string of(int a, int b) { return std::to_string(a) + " of " + std::to_string(b); }

double pct(int a, int b) { return b > 0 ? 100.0 * a / b : kNoValue; }

SweepTarget target(std::string id, std::string description, double value, double limit,
                   bool at_most, std::string figure, bool vacuous = false) {
  SweepTarget t{std::move(id), std::move(description), value, limit, at_most,
                false,         std::move(figure)};
  t.met = vacuous || (!std::isnan(value) && (at_most ? value <= limit : value >= limit));
  return t;
}

std::vector<SweepTarget> make_targets(const SweepStats& adv, const SweepStats& app) {
  std::vector<SweepTarget> t;
  auto rate = [](int a, int b) { return fmt(pct(a, b), "%.1f %%") + " (" + of(a, b) + ")"; };
  t.push_back(target("advisory.final_class_right",
                     "advisory: final class right, % of faulty joints", adv.final_right_pct(), 99,
                     false, rate(adv.final_right, adv.faulty_joints)));
  t.push_back(target("advisory.first_committed_right",
                     "advisory: first committed class right, % of faulty joints",
                     adv.first_right_pct(), 97, false, rate(adv.first_right, adv.faulty_joints)));
  t.push_back(
      target("advisory.class_changes", "advisory: committed class changes per faulty joint",
             adv.changes_mean, 0.2, true,
             fmt(adv.changes_mean, "%.3f") + " (max " + std::to_string(adv.changes_max) + ")"));
  t.push_back(target("advisory.isolation_errors", "advisory: isolation errors",
                     adv.isolation_errors, 0, true, std::to_string(adv.isolation_errors)));
  t.push_back(target("advisory.false_alarms", "advisory: false alarms", adv.false_alarms, 0, true,
                     std::to_string(adv.false_alarms) + " (" +
                         std::to_string(adv.fault_free_false_alarms) + " in " +
                         std::to_string(adv.fault_free_runs) + " fault-free runs)"));
  t.push_back(target("applied.final_class_right", "applied: final class right, % of faulty joints",
                     app.final_right_pct(), 95, false, rate(app.final_right, app.faulty_joints)));
  int safe = 0, candidates = 0;
  for (FaultType ty : {FaultType::kFreeSwinging, FaultType::kLocked}) {
    safe += app.by_class[fault_type_index(ty)].safe_within_100ms;
    candidates += app.by_class[fault_type_index(ty)].safe_candidates;
  }
  t.push_back(target("applied.safe_within_100ms",
                     "applied: free-swinging and locked joints held or braked within 100 ms of detection, %",
                     pct(safe, candidates), 100, false, rate(safe, candidates), candidates == 0));
  t.push_back(target("applied.staggered_second_classed",
                     "applied: staggered second faults moving at onset, detected and classed, %",
                     pct(app.staggered_moving_classed, app.staggered_moving), 100, false,
                     rate(app.staggered_moving_classed, app.staggered_moving),
                     app.staggered_moving == 0));
  for (FaultType ty : {FaultType::kFreeSwinging, FaultType::kLocked, FaultType::kSaturated}) {
    const std::string name(fault_type_name(ty));
    const Quantiles& q = adv.by_class[fault_type_index(ty)].delay_mu_filtered_ms;
    const std::string n = " (n " + std::to_string(q.n) + ")";
    t.push_back(target("advisory.delay_mu_p50." + name,
                       "advisory: " + name + " detection delay after alpha |zeta| / beta > mu, p50, ms", q.p50,
                       20, true, fmt(q.p50, "%.0f ms") + n));
    t.push_back(target("advisory.delay_mu_p90." + name,
                       "advisory: " + name + " detection delay after alpha |zeta| / beta > mu, p90, ms", q.p90,
                       100, true, fmt(q.p90, "%.0f ms") + n));
  }
  auto rel = [](const Quantiles& q) {
    return fmt(100 * q.p90, "%.2f %%") + " (n " + std::to_string(q.n) + ")";
  };
  t.push_back(target("advisory.ramp_slope_error_p90", "advisory: ramp slope relative error, p90, %",
                     100 * adv.slope_rel_error.p90, 5, true, rel(adv.slope_rel_error)));
  t.push_back(target("advisory.tau_max_error_p90",
                     "advisory: saturated tau_max relative error, p90, %",
                     100 * adv.tau_max_rel_error.p90, 5, true, rel(adv.tau_max_rel_error)));
  for (FaultType ty : kTypes) {
    const std::string name(fault_type_name(ty));
    const Quantiles& q = adv.by_class[fault_type_index(ty)].ident_rel_rms;
    t.push_back(target("advisory.identification_p90." + name,
                       "advisory: " + name + " identification relative RMS error, p90", q.p90, 0.05,
                       true, fmt(q.p90, "%.4f") + " (n " + std::to_string(q.n) + ")"));
  }
  return t;
}

Json jnum(double x) { return std::isnan(x) ? Json(nullptr) : Json(x); }

Json quantiles_json(const Quantiles& q) {
  return {{"p50", jnum(q.p50)}, {"p90", jnum(q.p90)}, {"n", q.n}};
}

Json confusion_json(const Confusion& m) {
  Json out = Json::object();
  for (int r = 0; r < 4; ++r) {
    Json row = Json::object();
    for (int c = 0; c < kConfusionColumns; ++c) row[kColumnNames[c]] = m[r][c];
    out[kColumnNames[r]] = row;
  }
  return out;
}

Json stats_json(const SweepStats& s) {
  Json by_class = Json::object();
  for (int t = 0; t < 4; ++t) {
    const ClassStats& c = s.by_class[t];
    Json j = {{"joints", c.joints},
              {"detection_delay_ms", quantiles_json(c.delay_ms)},
              {"detection_delay_after_mu_ms", quantiles_json(c.delay_mu_ms)},
              {"detection_delay_after_filtered_mu_ms", quantiles_json(c.delay_mu_filtered_ms)},
              {"time_to_final_class_ms", quantiles_json(c.time_to_final_ms)},
              {"identification_relative_rms", quantiles_json(c.ident_rel_rms)}};
    if (t == fault_type_index(FaultType::kFreeSwinging) ||
        t == fault_type_index(FaultType::kLocked)) {
      j["safe_within_100ms"] = {{"joints", c.safe_candidates}, {"safe", c.safe_within_100ms}};
    }
    by_class[kColumnNames[t]] = j;
  }
  return {{"runs", s.runs},
          {"fault_free_runs", s.fault_free_runs},
          {"faulty_joints", s.faulty_joints},
          {"undetectable_joints", s.undetectable_joints},
          {"true_ties", {{"locked_joints", s.true_ties}, {"final_free_swinging", s.true_ties_free_swinging}}},
          {"final_class_right_pct", jnum(s.final_right_pct())},
          {"first_committed_right_pct", jnum(s.first_right_pct())},
          {"class_changes", {{"mean", jnum(s.changes_mean)}, {"max", s.changes_max}}},
          {"confusion_final", confusion_json(s.final_confusion)},
          {"confusion_first", confusion_json(s.first_confusion)},
          {"by_class", by_class},
          {"ramp_slope_relative_error", quantiles_json(s.slope_rel_error)},
          {"tau_max_relative_error", quantiles_json(s.tau_max_rel_error)},
          {"isolation_errors", s.isolation_errors},
          {"false_alarms",
           {{"total", s.false_alarms}, {"in_fault_free_runs", s.fault_free_false_alarms}}},
          {"fault_free_residual",
           {{"peak_over_mu", s.fault_free_peak}, {"fault_free_s", s.fault_free_s}}},
          {"staggered_second",
           {{"faults", s.staggered_seconds},
            {"moving_at_onset", s.staggered_moving},
            {"moving_detected_and_classed", s.staggered_moving_classed}}},
          {"wall_s_sum", s.wall_s}};
}

void confusion_md(std::string& md, const char* title, const Confusion& m) {
  md += std::string("\n") + title + " (rows: true class)\n\n| true \\ diagnosed |";
  for (const char* c : kColumnNames) md += std::string(" ") + c + " |";
  md += "\n|---|---|---|---|---|---|---|\n";
  for (int r = 0; r < 4; ++r) {
    md += std::string("| ") + kColumnNames[r] + " |";
    for (int c = 0; c < kConfusionColumns; ++c) md += " " + std::to_string(m[r][c]) + " |";
    md += "\n";
  }
}

std::string pair_ms(const Quantiles& q) {
  return fmt(q.p50, "%.0f") + " / " + fmt(q.p90, "%.0f") + " (" + std::to_string(q.n) + ")";
}

void mode_md(std::string& md, int mode, const SweepSummary& s) {
  const SweepStats& all = s.modes[mode];
  md += std::string("\n## ") + (mode == 0 ? "Advisory" : "Applied") + "\n\n";
  md +=
      "| condition | runs | faulty joints | never detectable | final class right | "
      "first committed right | class changes mean / max | isolation errors | false alarms | "
      "in fault-free runs |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n";
  auto row = [&md](const std::string& name, const SweepStats& x) {
    md += "| " + name + " | " + std::to_string(x.runs) + " | " + std::to_string(x.faulty_joints) +
          " | " + std::to_string(x.undetectable_joints) + " | " + fmt(x.final_right_pct(), "%.1f %%") + " | " +
          fmt(x.first_right_pct(), "%.1f %%") + " | " + fmt(x.changes_mean, "%.3f") + " / " +
          std::to_string(x.changes_max) + " | " + std::to_string(x.isolation_errors) + " | " +
          std::to_string(x.false_alarms) + " | " + std::to_string(x.fault_free_false_alarms) +
          " of " + std::to_string(x.fault_free_runs) + " runs |\n";
  };
  for (SweepCondition c : kConditions) {
    row(std::string(condition_name(c)), s.by_condition[mode][static_cast<int>(c)]);
  }
  row("**all**", all);
  confusion_md(md, "Final committed class", all.final_confusion);
  confusion_md(md, "First committed class", all.first_confusion);
  md += "\nTrue ties (locked joints whose free-swinging twin never moved one encoder count; the "
        "tie rule names them free-swinging, counted right): " +
        std::to_string(all.true_ties) + ", " + std::to_string(all.true_ties_free_swinging) +
        " of them ended free-swinging.\n";
  md +=
      "\nPer class, ms p50 / p90 (n):\n\n"
      "| class | joints | detection delay from onset | from \\|ζ\\| > μ | from α\\|ζ\\|/β > μ | "
      "detection to final class | identification rel. RMS p90 |";
  if (mode == 1) md += " held or braked within 100 ms of detection |";
  md += mode == 1 ? "\n|---|---|---|---|---|---|---|---|\n" : "\n|---|---|---|---|---|---|---|\n";
  for (int t = 0; t < 4; ++t) {
    const ClassStats& c = all.by_class[t];
    md += std::string("| ") + kColumnNames[t] + " | " + std::to_string(c.joints) + " | " +
          pair_ms(c.delay_ms) + " | " + pair_ms(c.delay_mu_ms) + " | " +
          pair_ms(c.delay_mu_filtered_ms) + " | " + pair_ms(c.time_to_final_ms) + " | " +
          fmt(c.ident_rel_rms.p90, "%.4f") + " |";
    if (mode == 1) {
      md +=
          c.safe_candidates > 0 ? " " + of(c.safe_within_100ms, c.safe_candidates) + " |" : " – |";
    }
    md += "\n";
  }
  md += "\nFitted parameter, relative error p90 (final class right): ramp slope " +
        fmt(100 * all.slope_rel_error.p90, "%.2f %%") + " (n " +
        std::to_string(all.slope_rel_error.n) + "), saturated τ_max " +
        fmt(100 * all.tau_max_rel_error.p90, "%.2f %%") + " (n " +
        std::to_string(all.tau_max_rel_error.n) + ").\n";
  md += "Staggered second faults: " + std::to_string(all.staggered_seconds) + ", moving at onset " +
        std::to_string(all.staggered_moving) + ", of those detected and classed " +
        std::to_string(all.staggered_moving_classed) + ".\n";
  md += "Largest residual while no fault was active: " + fmt(all.fault_free_peak[0], "%.2f") +
        " μ₁, " + fmt(all.fault_free_peak[1], "%.2f") + " μ₂, over " +
        fmt(all.fault_free_s, "%.0f") + " s of fault-free steps.\n";
}

}  // namespace

std::string_view condition_name(SweepCondition c) {
  switch (c) {
    case SweepCondition::kNominal: return "nominal";
    case SweepCondition::kNoise: return "noise_1.5x";
    case SweepCondition::kInertiaMismatch: return "inertia_5pct";
    case SweepCondition::kFrictionMismatch: return "friction_10pct";
  }
  return "?";
}

std::string_view kind_name(SweepKind k) {
  switch (k) {
    case SweepKind::kFaultFree: return "fault_free";
    case SweepKind::kSingle: return "single";
    case SweepKind::kSimultaneous: return "simultaneous";
    case SweepKind::kStaggered: return "staggered";
  }
  return "?";
}

SystemParams case_params(const SweepBase& base, const SweepCase& c) {
  ConfigBuilder b;
  b.add_file(base.scenario);
  for (const auto& f : base.configs) b.add_file(f);
  const std::string who = "sweep case " + std::to_string(c.index);
  b.set("run.seed=" + std::to_string(c.seed), who);
  b.set("run.duration_s=" + num(c.duration_s), who);
  b.set(std::string("supervisor.apply_responses=") + (c.applied ? "true" : "false"), who);
  const config::Config layered = b.config();
  const auto& m = layered.plant().mismatch();
  switch (c.condition) {
    case SweepCondition::kNominal: break;
    case SweepCondition::kNoise:
      b.set("plant.sensors.noise_scale=" + num(1.5 * layered.plant().sensors().noise_scale()), who);
      break;
    case SweepCondition::kInertiaMismatch:
      b.add_mismatch("p1=" + num(1.05 * m.p1()));
      b.add_mismatch("p2=" + num(1.05 * m.p2()));
      b.add_mismatch("p3=" + num(1.05 * m.p3()));
      break;
    case SweepCondition::kFrictionMismatch:
      b.add_mismatch("fd1=" + num(1.1 * m.fd1()));
      b.add_mismatch("fd2=" + num(1.1 * m.fd2()));
      b.add_mismatch("fs1=" + num(1.1 * m.fs1()));
      b.add_mismatch("fs2=" + num(1.1 * m.fs2()));
      break;
  }
  for (const SweepFault& f : c.faults) {
    std::string spec = "joint=" + std::to_string(f.joint + 1) +
                       ",type=" + std::string(fault_type_name(f.type)) + ",onset=" + num(f.onset_s);
    if (f.type == FaultType::kRamp) spec += ",slope=" + num(f.slope);
    if (f.type == FaultType::kSaturated) spec += ",tau_max=" + num(f.tau_max);
    b.add_fault(spec);
  }
  for (const auto& s : base.sets) b.set(s);
  return b.build();
}

SweepPeaks peak_torques(const SweepBase& base) {
  SweepPeaks peaks{};
  for (SweepCondition cond : kConditions) {
    SweepCase c;
    c.condition = cond;
    const SystemParams p = case_params(base, c);
    Simulation sim(p);
    auto& peak = peaks[static_cast<int>(cond)];
    sim.run([&peak](const StepView& v) {
      for (int i = 0; i < kSweepJoints && i < v.command.tau.size(); ++i) {
        peak[i] = std::max(peak[i], std::abs(v.command.tau[i]));
      }
    });
  }
  return peaks;
}

std::vector<SweepCase> standard_cases(uint64_t seed, const SweepPeaks& peaks) {
  Generator g(seed, peaks);
  for (SweepCondition cond : kConditions) {
    for (FaultType t : kTypes) {
      for (int joint = 0; joint < kSweepJoints; ++joint) {
        for (int rep = 0; rep < 14; ++rep) g.single(cond, joint, t);
      }
    }
    for (int i = 0; i < 14; ++i) g.simultaneous(cond);
    for (int i = 0; i < 20; ++i) g.staggered(cond);
    for (int i = 0; i < 6; ++i) g.fault_free(cond);
  }
  return g.take();
}

std::vector<SweepCase> small_cases(uint64_t seed, const SweepPeaks& peaks) {
  Generator g(seed, peaks);
  for (FaultType t : kTypes) {
    for (int joint = 0; joint < kSweepJoints; ++joint) {
      for (int rep = 0; rep < 4; ++rep) g.single(SweepCondition::kNominal, joint, t);
    }
  }
  for (int c = 1; c < kSweepConditionCount; ++c) g.single(kConditions[c], c % 2, kTypes[c]);
  g.staggered(SweepCondition::kNominal);
  g.simultaneous(SweepCondition::kNominal);
  for (SweepCondition cond : kConditions) g.fault_free(cond);
  return g.take();
}

ClassHistory class_history(const std::vector<Diagnosis>& diagnoses, int joint, double from_s) {
  ClassHistory h;
  for (const Diagnosis& d : diagnoses) {
    if (d.joint != joint || d.t < from_s || !d.committed()) continue;
    if (h.first == FaultClass::kNone) {
      h.first = d.cls;
      h.t_first = d.t;
    } else if (d.cls != h.last) {
      ++h.changes;
    }
    if (d.cls != h.last) h.t_last = d.t;
    h.last = d.cls;
    h.fit = d.fit;
  }
  return h;
}

CaseMeter::CaseMeter(std::vector<SweepFault> faults, const Vec& mu, double gain, double dt)
    : faults_(std::move(faults)), mu_(mu), gain_(gain), half_dt_(0.5 * dt) {
  fault_of_.fill(-1);
  for (size_t f = 0; f < faults_.size(); ++f) {
    const int j = faults_[f].joint;
    if (j < 0 || j >= mu_.size()) throw std::invalid_argument("a sweep fault on no joint");
    if (fault_of_[j] >= 0) throw std::invalid_argument("two sweep faults on one joint");
    fault_of_[j] = static_cast<int>(f);
  }
}

bool CaseMeter::active(int joint, double t) const {
  return fault_of_[joint] >= 0 && t >= faults_[fault_of_[joint]].onset_s - half_dt_;
}

void CaseMeter::add(double t, const PlantTruth& truth, const DetectorResult& det,
                    const TorqueCommand& cmd) {
  const int n = static_cast<int>(mu_.size());
  bool any_fault = false;
  for (int i = 0; i < n; ++i) any_fault |= active(i, t);
  if (!any_fault) {
    ++fault_free_steps_;
    for (int i = 0; i < n; ++i) peak_[i] = std::max(peak_[i], std::abs(det.eps[i]) / mu_[i]);
  }
  for (int i = 0; i < n; ++i) {
    Joint& j = joints_[i];
    const bool started = active(i, t);
    if (started && !seen_onset_[i]) {
      seen_onset_[i] = true;
      j.moving_at_onset = std::abs(truth.dq[i]) > kMovingSpeed;
      j.held_at_onset = truth.held[i];
    }
    const double z = started ? std::abs(truth.zeta[i]) : 0.0;
    if (std::isnan(j.t_exceed) && z > mu_[i]) j.t_exceed = t;
    if (std::isnan(j.t_exceed_filtered) && gain_ * z > mu_[i]) j.t_exceed_filtered = t;
    if (det.new_detection[i]) {
      if (started) {
        if (std::isnan(j.t_detect)) j.t_detect = t;
      } else {
        bool other = false;
        for (int k = 0; k < n; ++k) other |= k != i && active(k, t);
        ++(other ? isolation_errors_ : false_alarms_);
      }
    }
    // Safe: held still (a lock or a brake) or its brake engaged by the command for this step.
    if (!std::isnan(j.t_detect) && std::isnan(j.t_held) && (truth.held[i] || cmd.brake[i])) {
      j.t_held = t;
    }
  }
}

namespace {
// The class a true tie between a locked and a free-swinging joint is given (the higher rank).
FaultClass tie_winner() {
  return tie_rank(FaultClass::kFreeSwinging) > tie_rank(FaultClass::kLocked) ? FaultClass::kFreeSwinging
                                                                             : FaultClass::kLocked;
}
bool right(const JointResult& j, FaultClass cls) {
  return j.faulty && (cls == class_of(j.fault.type) || (j.true_tie && cls == tie_winner()));
}
}  // namespace

bool JointResult::final_right() const { return right(*this, final_class); }
bool JointResult::first_right() const { return right(*this, first_class); }

CaseResult make_result(const SweepCase& c, const CaseMeter& meter,
                       const std::vector<Diagnosis>& diagnoses,
                       const std::vector<IdentificationRecord>& identification) {
  CaseResult r;
  r.index = c.index;
  r.isolation_errors = meter.isolation_errors();
  r.false_alarms = meter.false_alarms();
  for (int i = 0; i < kSweepJoints; ++i) r.fault_free_peak[i] = meter.fault_free_peak()[i];
  r.fault_free_s = meter.fault_free_s();
  for (size_t f = 0; f < c.faults.size(); ++f) {
    const SweepFault& fault = c.faults[f];
    if (fault.joint < 0 || fault.joint >= kSweepJoints) continue;
    const CaseMeter::Joint& m = meter.joint(fault.joint);
    JointResult& j = r.joints[fault.joint];
    j.faulty = true;
    j.fault = fault;
    j.second = c.kind == SweepKind::kStaggered && f == 1;
    j.moving_at_onset = m.moving_at_onset;
    j.held_at_onset = m.held_at_onset;
    j.detected = !std::isnan(m.t_detect);
    j.detectable = !std::isnan(m.t_exceed_filtered);
    j.t_detect_s = m.t_detect;
    j.delay_ms = (m.t_detect - fault.onset_s) * 1e3;
    j.delay_mu_ms = (m.t_detect - m.t_exceed) * 1e3;
    j.delay_mu_filtered_ms = (m.t_detect - m.t_exceed_filtered) * 1e3;
    const ClassHistory h = class_history(diagnoses, fault.joint, fault.onset_s - 1e-9);
    j.first_class = h.first;
    j.t_first_s = h.t_first;
    j.final_class = h.last;
    j.class_changes = h.changes;
    j.time_to_final_ms = (h.t_last - m.t_detect) * 1e3;
    if (j.final_right() && fault.type == FaultType::kRamp) {
      j.fit = h.fit.slope;
      j.fit_rel_error = std::abs(j.fit - fault.slope) / std::abs(fault.slope);
    } else if (j.final_right() && fault.type == FaultType::kSaturated) {
      j.fit = h.fit.tau_max;
      j.fit_rel_error = std::abs(j.fit - fault.tau_max) / std::abs(fault.tau_max);
    }
    for (const IdentificationRecord& w : identification) {
      if (w.joint == fault.joint && w.samples > 0 && w.sum_fault2 > 0) {
        j.ident_rel_rms = std::sqrt(w.sum_err2 / w.samples) / std::sqrt(w.sum_fault2 / w.samples);
      }
    }
    if (c.applied && j.detected && !std::isnan(m.t_held)) j.safe_ms = (m.t_held - m.t_detect) * 1e3;
  }
  return r;
}

CaseResult run_case(const SweepBase& base, const SweepCase& c) {
  const auto t0 = std::chrono::steady_clock::now();
  const SystemParams p = case_params(base, c);
  Simulation sim(p);
  CaseMeter meter(c.faults, p.detector.mu, p.detector.alpha / p.detector.beta, p.dt);
  sim.run([&meter](const StepView& v) { meter.add(v.sample.t, v.truth, v.detection, v.command); });
  CaseResult r =
      make_result(c, meter, sim.supervisor().diagnoses(), sim.evaluator().identification());
  r.steps = sim.steps_done();
  // Each locked joint again, free-swinging from the same onset: does it move at all?
  for (size_t f = 0; f < c.faults.size(); ++f) {
    if (c.faults[f].type != FaultType::kLocked) continue;
    SweepCase alt = c;
    alt.faults[f].type = FaultType::kFreeSwinging;
    const int joint = c.faults[f].joint;
    const double from = c.faults[f].onset_s - 0.5 * p.dt;
    double q0 = NAN, travel = 0.0;
    Simulation other(case_params(base, alt));
    other.run([&](const StepView& v) {
      if (v.truth.t < from) return;
      if (std::isnan(q0)) q0 = v.truth.q[joint];
      travel = std::max(travel, std::abs(v.truth.q[joint] - q0));
    });
    JointResult& j = r.joints[joint];
    j.free_travel = travel;
    const auto& sen = p.plant.sensors;
    const double count = sen.ideal || joint >= static_cast<int>(sen.quantum.size()) ? 0.0 : sen.quantum[joint];
    j.true_tie = travel <= count;
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

double percentile(std::vector<double> values, double p) {
  if (values.empty()) return kNoValue;
  std::sort(values.begin(), values.end());
  const double pos = std::clamp(p, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (pos - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

int confusion_column(FaultClass c) {
  switch (c) {
    case FaultClass::kFreeSwinging: return 0;
    case FaultClass::kLocked: return 1;
    case FaultClass::kRamp: return 2;
    case FaultClass::kSaturated: return 3;
    case FaultClass::kUnknown: return 4;
    default: return 5;
  }
}

int fault_type_index(FaultType t) { return static_cast<int>(t); }

double SweepStats::final_right_pct() const { return pct(final_right, faulty_joints); }
double SweepStats::first_right_pct() const { return pct(first_right, faulty_joints); }

const SweepTarget* SweepSummary::target(const std::string& id) const {
  for (const auto& t : targets) {
    if (t.id == id) return &t;
  }
  return nullptr;
}

SweepSummary summarize(const std::vector<SweepCase>& cases,
                       const std::vector<CaseResult>& results) {
  if (cases.size() != results.size()) throw std::invalid_argument("cases and results differ");
  std::array<Acc, 2> modes;
  std::array<std::array<Acc, kSweepConditionCount>, 2> conds;
  for (size_t i = 0; i < cases.size(); ++i) {
    if (cases[i].index != results[i].index) throw std::invalid_argument("results out of order");
    const int m = cases[i].applied ? 1 : 0;
    modes[m].add(cases[i], results[i]);
    conds[m][static_cast<int>(cases[i].condition)].add(cases[i], results[i]);
  }
  SweepSummary s;
  for (int m = 0; m < 2; ++m) {
    s.modes[m] = modes[m].finish();
    for (int c = 0; c < kSweepConditionCount; ++c) s.by_condition[m][c] = conds[m][c].finish();
  }
  s.targets = make_targets(s.modes[0], s.modes[1]);
  return s;
}

std::string cases_csv(const std::vector<SweepCase>& cases, const std::vector<CaseResult>& results,
                      bool wall_time) {
  if (cases.size() != results.size()) throw std::invalid_argument("cases and results differ");
  std::string out = "index,kind,condition,mode,seed,duration_s";
  static const char* kJointColumns[] = {
      "class",           "onset_s",          "slope",
      "tau_max",         "tau_max_fraction", "second",
      "moving_at_onset", "detected",         "t_detect_s",
      "delay_ms",        "delay_mu_ms",      "delay_mu_filtered_ms",
      "first_class",     "t_first_s",        "final_class",
      "class_changes",   "time_to_final_ms", "fit",
      "fit_rel_error",   "ident_rel_rms",    "safe_ms",
      "detectable",      "free_travel",      "true_tie"};
  for (int j = 1; j <= kSweepJoints; ++j) {
    for (const char* c : kJointColumns) out += ",j" + std::to_string(j) + "_" + c;
  }
  out += ",isolation_errors,false_alarms,steps";
  out += wall_time ? ",wall_s\n" : "\n";
  auto g = [](double x) {
    if (std::isnan(x)) return std::string();
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", x);
    return std::string(buf);
  };
  auto b = [](bool x) { return std::string(x ? "true" : "false"); };
  for (size_t i = 0; i < cases.size(); ++i) {
    const SweepCase& c = cases[i];
    const CaseResult& r = results[i];
    out += std::to_string(c.index) + "," + std::string(kind_name(c.kind)) + "," +
           std::string(condition_name(c.condition)) + "," + (c.applied ? "applied" : "advisory") +
           "," + std::to_string(c.seed) + "," + g(c.duration_s);
    for (const JointResult& j : r.joints) {
      if (!j.faulty) {
        out += std::string(std::size(kJointColumns), ',');
        continue;
      }
      const bool ramp = j.fault.type == FaultType::kRamp;
      const bool sat = j.fault.type == FaultType::kSaturated;
      out += "," + std::string(fault_type_name(j.fault.type)) + "," + g(j.fault.onset_s) + "," +
             (ramp ? g(j.fault.slope) : "") + "," + (sat ? g(j.fault.tau_max) : "") + "," +
             (sat ? g(j.fault.tau_max_fraction) : "") + "," + b(j.second) + "," +
             b(j.moving_at_onset) + "," + b(j.detected) + "," + g(j.t_detect_s) + "," +
             g(j.delay_ms) + "," + g(j.delay_mu_ms) + "," + g(j.delay_mu_filtered_ms) + "," +
             std::string(fault_class_name(j.first_class)) + "," + g(j.t_first_s) + "," +
             std::string(fault_class_name(j.final_class)) + "," + std::to_string(j.class_changes) +
             "," + g(j.time_to_final_ms) + "," + g(j.fit) + "," + g(j.fit_rel_error) + "," +
             g(j.ident_rel_rms) + "," + g(j.safe_ms) + "," + b(j.detectable) + "," +
             g(j.free_travel) + "," + (j.fault.type == FaultType::kLocked ? b(j.true_tie) : "");
    }
    out += "," + std::to_string(r.isolation_errors) + "," + std::to_string(r.false_alarms) + "," +
           std::to_string(r.steps);
    out += wall_time ? "," + g(r.wall_s) + "\n" : "\n";
  }
  return out;
}

std::string summary_json(const SweepSummary& s, const SweepInfo& info) {
  Json targets = Json::array();
  for (const auto& t : s.targets) {
    targets.push_back({{"id", t.id},
                       {"description", t.description},
                       {"value", jnum(t.value)},
                       {"limit", t.limit},
                       {"compare", t.at_most ? "<=" : ">="},
                       {"met", t.met},
                       {"figure", t.figure}});
  }
  Json modes = Json::object();
  for (int m = 0; m < 2; ++m) {
    Json by_cond = Json::object();
    for (SweepCondition c : kConditions) {
      by_cond[std::string(condition_name(c))] = stats_json(s.by_condition[m][static_cast<int>(c)]);
    }
    modes[m == 0 ? "advisory" : "applied"] = {{"all", stats_json(s.modes[m])},
                                              {"by_condition", by_cond}};
  }
  Json j = {{"sweep",
             {{"command", info.command},
              {"label", info.label},
              {"cases", info.cases},
              {"seed", info.seed},
              {"runs", s.modes[0].runs + s.modes[1].runs},
              {"jobs", info.jobs},
              {"wall_s", info.wall_s}}},
            {"targets", targets},
            {"modes", modes}};
  return j.dump(2) + "\n";
}

std::string summary_markdown(const SweepSummary& s, const SweepInfo& info) {
  int met = 0;
  for (const auto& t : s.targets) met += t.met;
  std::string md = "# rfdi sweep\n\n";
  md += "- command: `" + info.command + "`\n";
  if (!info.label.empty()) md += "- label: " + info.label + "\n";
  md += "- cases: " + info.cases + ", sweep seed " + std::to_string(info.seed) + ", " +
        std::to_string(s.modes[0].runs + s.modes[1].runs) + " runs (" +
        std::to_string(s.modes[0].runs) + " advisory, " + std::to_string(s.modes[1].runs) +
        " applied)\n";
  md += "- wall time: " + fmt(info.wall_s, "%.1f s") + " on " + std::to_string(info.jobs) +
        " jobs (the runs' sum: " + fmt(s.modes[0].wall_s + s.modes[1].wall_s, "%.1f s") + ")\n";
  md += "\n## Targets (" + std::to_string(met) + " of " + std::to_string(s.targets.size()) +
        " met)\n\n| target | value | limit | |\n|---|---|---|---|\n";
  for (const auto& t : s.targets) {
    md += "| " + cell(t.description) + " | " + cell(t.figure) + " | " + (t.at_most ? "≤ " : "≥ ") +
          fmt(t.limit, "%g") + " | " +
          (t.met ? (std::isnan(t.value) ? "met (no case)" : "met") : "**missed**") + " |\n";
  }
  mode_md(md, 0, s);
  mode_md(md, 1, s);
  return md;
}

}  // namespace rfdi
