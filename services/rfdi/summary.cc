#include "services/rfdi/summary.h"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace rfdi {
namespace {

using nlohmann::json;

// Throws std::runtime_error naming what of the report schema (README "Commands") `r` lacks.
void check_report(const json& r) {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw std::runtime_error("not an rfdi report: " + what);
  };
  need(r.is_object(), "expected a JSON object, got " + std::string(r.type_name()));
  need(r.contains("scenario") && r["scenario"].is_string(), "no \"scenario\" string");
  for (const char* key : {"detections", "diagnoses", "identification", "false_alarms"}) {
    need(r.contains(key) && r[key].is_array(), std::string("no \"") + key + "\" list");
  }
  for (const auto& d : r["detections"]) {
    need(d.is_object() && d.contains("joint") && d["joint"].is_number_integer() &&
             d.contains("delay_ms") && d["delay_ms"].is_number(),
         "a detection without an integer \"joint\" and a number \"delay_ms\"");
  }
  for (const auto& d : r["diagnoses"]) {
    need(d.is_object() && d.contains("joint") && d["joint"].is_number_integer() &&
             d.contains("class") && d["class"].is_string() && d.contains("params") &&
             d["params"].is_object(),
         "a diagnosis without \"joint\", \"class\" and \"params\"");
    for (const char* key : {"slope_nm_per_s", "tau_max_nm"}) {
      need(!d["params"].contains(key) || d["params"][key].is_number(),
           std::string("a diagnosis whose \"") + key + "\" is not a number");
    }
  }
  for (const auto& w : r["identification"]) {
    need(w.is_object() && w.contains("joint") && w["joint"].is_number_integer(),
         "an identification entry without an integer \"joint\"");
  }
}

}  // namespace

int print_summary(const std::vector<std::string>& reports) {
  // Every report is read and checked first: a bad one prints nothing of the table.
  std::vector<json> loaded;
  for (const auto& path : reports) {
    try {
      std::ifstream in(path);
      if (!in) throw std::runtime_error("cannot read");
      json r = json::parse(in);
      check_report(r);
      loaded.push_back(std::move(r));
    } catch (const std::exception& e) {
      std::cerr << "rfdi summary: " << path << ": " << e.what() << "\n";
      return 2;
    }
  }
  std::printf("%-22s %5s %10s %8s %14s %-14s %s\n", "scenario", "joint", "delay_ms", "rel_err",
              "param", "final class", "false alarms");
  for (const json& r : loaded) {
    std::map<int, json> last;
    for (const auto& d : r["diagnoses"]) last[d["joint"].get<int>()] = d;
    for (const auto& d : r["detections"]) {
      const int j = d["joint"].get<int>();
      double rel = -1;
      for (const auto& w : r["identification"]) {
        if (w["joint"] == j && w.contains("relative_rms_error") &&
            w["relative_rms_error"].is_number()) {
          rel = w["relative_rms_error"].get<double>();
        }
      }
      std::string cls = "-", param = "-";
      if (last.count(j)) {
        cls = last[j]["class"].get<std::string>();
        const auto& p = last[j]["params"];
        char buf[64];
        if (p.contains("slope_nm_per_s")) {
          std::snprintf(buf, sizeof buf, "%.4f N*m/s", p["slope_nm_per_s"].get<double>());
          param = buf;
        } else if (p.contains("tau_max_nm")) {
          std::snprintf(buf, sizeof buf, "%.3f N*m", p["tau_max_nm"].get<double>());
          param = buf;
        }
      }
      std::printf("%-22s %5d %10.0f %8.4f %14s %-14s %zu\n",
                  r["scenario"].get<std::string>().c_str(), j, d["delay_ms"].get<double>(), rel,
                  param.c_str(), cls.c_str(), r["false_alarms"].size());
    }
  }
  return 0;
}

}  // namespace rfdi
