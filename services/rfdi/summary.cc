#include "services/rfdi/summary.h"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

namespace rfdi {

int print_summary(const std::vector<std::string>& reports) {
  std::printf("%-22s %5s %10s %8s %14s %-14s %s\n", "scenario", "joint", "delay_ms", "rel_err",
              "param", "final class", "false alarms");
  for (const auto& path : reports) {
    nlohmann::json r;
    try {
      std::ifstream in(path);
      if (!in) throw std::runtime_error("cannot read");
      r = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      std::cerr << "rfdi summary: " << path << ": " << e.what() << "\n";
      return 2;
    }
    std::map<int, nlohmann::json> last;
    for (const auto& d : r["diagnoses"]) last[d["joint"].get<int>()] = d;
    for (const auto& d : r["detections"]) {
      const int j = d["joint"];
      double rel = -1;
      for (const auto& w : r["identification"]) {
        if (w["joint"] == j && w["relative_rms_error"].is_number()) rel = w["relative_rms_error"];
      }
      std::string cls = "-", param = "-";
      if (last.count(j)) {
        cls = last[j]["class"];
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
