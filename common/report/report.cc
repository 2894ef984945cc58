#include "common/report/report.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace rfdi {
namespace {

Json joint_id(int j) { return j < 0 ? Json(nullptr) : Json(j + 1); }

Json fault_params(const FaultSpec& f) {
  Json p = Json::object();
  if (f.type == FaultType::kRamp) p["slope_nm_per_s"] = f.slope;
  if (f.type == FaultType::kSaturated) p["tau_max_nm"] = f.tau_max;
  return p;
}

}  // namespace

Json make_report(const SystemParams& p, const std::string& mode, int64_t steps,
                 const Evaluator& eval, const SupervisorRecord& sup, IdentifierMethod method,
                 const Timing& timing) {
  Json r;
  r["report_version"] = 1;
  r["scenario"] = p.scenario;
  r["mode"] = mode;
  r["seed"] = p.seed;
  r["dt_s"] = p.dt;
  r["duration_s"] = p.duration_s;
  r["steps"] = steps;

  Json faults = Json::array();
  for (const auto& f : eval.faults()) {
    faults.push_back({{"joint", f.joint + 1},
                      {"type", fault_type_name(f.type)},
                      {"onset_s", f.onset_s},
                      {"params", fault_params(f)}});
  }
  r["faults"] = faults;

  Json det = Json::array(), fa = Json::array();
  for (const auto& d : eval.detections()) {
    if (d.false_alarm) {
      fa.push_back({{"joint", d.joint + 1}, {"t_s", d.t}});
    } else {
      det.push_back({{"joint", d.joint + 1}, {"t_s", d.t}, {"delay_ms", d.delay_ms}});
    }
  }
  r["detections"] = det;
  r["false_alarms"] = fa;

  Json ident = Json::array();
  for (const auto& w : eval.identification()) {
    Json e = {{"joint", w.joint + 1},
              {"method", identifier_method_name(method)},
              {"window_s", {w.from, w.to}}};
    if (w.samples > 0) {
      const double err = std::sqrt(w.sum_err2 / w.samples);
      const double fault = std::sqrt(w.sum_fault2 / w.samples);
      e["rms_error_nm"] = err;
      e["rms_fault_nm"] = fault;
      e["relative_rms_error"] = fault > 0 ? Json(err / fault) : Json(nullptr);
    } else {
      e["rms_error_nm"] = e["rms_fault_nm"] = e["relative_rms_error"] = nullptr;
    }
    e["samples"] = w.samples;
    ident.push_back(e);
  }
  r["identification"] = ident;

  Json diag = Json::array();
  for (const auto& d : sup.diagnoses) {
    Json params = Json::object();
    if (d.cls == FaultClass::kRamp) {
      params["slope_nm_per_s"] = d.fit.slope;
      params["ramp_start_s"] = d.fit.ramp_start;
    }
    if (d.cls == FaultClass::kSaturated) params["tau_max_nm"] = d.fit.tau_max;
    Json candidates = Json::object();
    for (FaultClass c : {FaultClass::kFreeSwinging, FaultClass::kLocked, FaultClass::kRamp,
                         FaultClass::kSaturated, FaultClass::kUnknown}) {
      const double pc = d.fit.candidates[static_cast<int>(c)];
      if (pc >= p.supervisor.candidate_min_probability) candidates[fault_class_name(c)] = pc;
    }
    diag.push_back({{"joint", d.joint + 1},
                    {"class", fault_class_name(d.cls)},
                    {"t_s", d.t},
                    {"confidence", d.fit.confidence},
                    {"params", params},
                    {"window_s", d.fit.window_s},
                    {"evidence",
                     {{"rms_free_nm", d.fit.rms_free},
                      {"rms_ramp_nm", d.fit.rms_ramp},
                      {"rms_saturated_nm", d.fit.rms_saturated},
                      {"tolerance_nm", d.fit.tolerance},
                      {"ramp_t_stat", d.fit.t_stat},
                      {"n_eff", d.fit.n_eff},
                      {"travel_rad", d.fit.travel}}},
                    {"candidates", candidates},
                    {"committed", d.committed()}});
  }
  r["diagnoses"] = diag;

  Json resp = Json::array();
  for (const auto& x : sup.responses) {
    Json e = {{"joint", joint_id(x.joint)},
              {"action", action_name(x.action)},
              {"t_s", x.t},
              {"applied", x.applied},
              {"effective_step", x.apply_step}};
    if (x.action == Action::kDerate) e["time_scale"] = x.time_scale;
    e["provisional"] = x.provisional;
    resp.push_back(e);
  }
  r["responses"] = resp;

  Json alerts = Json::array();
  for (const auto& a : sup.alerts) {
    alerts.push_back({{"id", a.id},
                      {"severity", severity_name(a.severity)},
                      {"joint", joint_id(a.joint)},
                      {"t_s", a.t},
                      {"text", a.text},
                      {"class", fault_class_name(a.cls)},
                      {"response", action_name(a.response)},
                      {"acknowledged", a.acknowledged}});
  }
  r["alerts"] = alerts;

  Json track = Json::array();
  const Vec rms = eval.tracking_rms();
  for (int i = 0; i < rms.size(); ++i) track.push_back(rms[i]);
  r["tracking_rms_error_rad"] = track;

  Json outcomes = Json::array();
  for (const auto& o : eval.outcomes()) {
    const Response& x = sup.responses[o.response_index];
    Json e = {{"action", action_name(x.action)},
              {"joint", joint_id(x.joint)},
              {"effective_t_s", o.t_apply},
              {"window_s", {o.t_apply, o.end}}};
    if (o.stops) e["time_to_rest_s"] = o.time_to_rest >= 0 ? Json(o.time_to_rest) : Json(nullptr);
    Json healthy = Json::array();
    for (int i = 0; i < rms.size(); ++i) {
      if (!o.healthy[i] || o.healthy_samples[i] == 0) continue;
      healthy.push_back(
          {{"joint", i + 1},
           {"tracking_rms_error_rad", std::sqrt(o.sum_track2[i] / o.healthy_samples[i])}});
    }
    e["healthy_joints"] = healthy;
    outcomes.push_back(e);
  }
  r["response_outcomes"] = outcomes;

  r["timing"] = {{"wall_s", timing.wall_s},
                 {"realtime_factor",
                  timing.wall_s > 0 ? Json(timing.simulated_s / timing.wall_s) : Json(nullptr)}};
  if (timing.extra.is_object()) {
    for (const auto& [key, value] : timing.extra.items()) r["timing"][key] = value;
  }
  return r;
}

void write_file_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename into place: " + std::strerror(errno));
  }
}

}  // namespace rfdi
