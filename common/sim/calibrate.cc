#include "common/sim/calibrate.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace rfdi {

PeakMeter::PeakMeter(std::string label, int n) {
  r_.label = std::move(label);
  r_.n = n;
}

void PeakMeter::add(const JointSample& s, const DetectorResult& det, const Detector& detector) {
  bool suspended = false;
  for (int i = 0; i < r_.n; ++i) {
    if (detector.suspended(i)) {
      suspended = true;
      continue;
    }
    const double e = std::abs(det.eps[i]);
    if (e > r_.peak[i]) {
      r_.peak[i] = e;
      r_.t_peak[i] = s.t;
    }
  }
  r_.suspended_steps += suspended;
  ++r_.steps;
  r_.duration_s = s.t;
}

Calibration calibrate(const std::vector<ResidualPeaks>& runs, double margin) {
  if (runs.empty()) throw std::invalid_argument("no fault-free run to calibrate from");
  if (!std::isfinite(margin) || margin <= 1.0) {
    throw std::invalid_argument("the margin must be a finite factor > 1 (got " +
                                exact_number(margin) + "): at 1 or below the calibration runs "
                                "themselves would raise detections");
  }
  Calibration c;
  c.n = runs.front().n;
  c.margin = margin;
  for (size_t r = 0; r < runs.size(); ++r) {
    if (runs[r].n != c.n) throw std::invalid_argument(runs[r].label + ": another joint count");
    for (int i = 0; i < c.n; ++i) {
      if (runs[r].peak[i] > c.peak[i]) {
        c.peak[i] = runs[r].peak[i];
        c.peak_run[i] = static_cast<int>(r);
      }
    }
  }
  for (int i = 0; i < c.n; ++i) {
    if (!(c.peak[i] > 0.0)) {
      throw std::invalid_argument("joint " + std::to_string(i + 1) +
                                  ": no residual at all (exact sensors and model?): no threshold "
                                  "follows from it");
    }
    c.mu[i] = margin * c.peak[i];
  }
  return c;
}

std::string exact_number(double x) {
  char buf[40];
  // No exponent where plain digits read as well (60, not 6e+01).
  const bool plain = std::abs(x) >= 1e-5 && std::abs(x) < 1e16;
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, x);
    if (plain && std::strchr(buf, 'e') != nullptr && digits < 17) continue;
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

namespace {

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

}  // namespace

std::string fragment_text(const Calibration& c, const std::vector<ResidualPeaks>& runs,
                          const std::vector<std::string>& about) {
  std::string s;
  for (const auto& line : about) s += "# " + line + "\n";
  s += "#\n# Peak fault-free |eps| per joint, N*m (at t, s):\n";
  for (const auto& r : runs) {
    s += "#   " + r.label + ":";
    for (int i = 0; i < c.n; ++i) {
      s += "  joint " + std::to_string(i + 1) + " " + fmt("%.6g", r.peak[i]) + " (" +
           fmt("%.3f", r.t_peak[i]) + ")";
    }
    s += "\n";
  }
  for (int i = 0; i < c.n; ++i) {
    s += "# joint " + std::to_string(i + 1) + ": largest " + exact_number(c.peak[i]) + " (" +
         runs[c.peak_run[i]].label + ") x margin " + exact_number(c.margin) + " = mu " +
         exact_number(c.mu[i]) + "\n";
  }
  s += "detector {\n  mu: [";
  for (int i = 0; i < c.n; ++i) s += (i ? ", " : "") + exact_number(c.mu[i]);
  s += "]\n}\n";
  return s;
}

}  // namespace rfdi
