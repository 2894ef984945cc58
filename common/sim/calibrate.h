// `rfdi calibrate`'s core: the largest fault-free residual per joint, and the detector thresholds
// (seed eq. 28: D[eps_i] = |eps_i| if |eps_i| > mu_i) set from it with a stated margin:
//
//   mu_i = margin * max over the runs of max over their steps of |eps_i|,
//
// over the steps at which the detector watches the joint (not braked, nor forgetting a brake:
// Detector::suspended), start-up included (the detector watches from the first sample). A
// margin > 1 leaves every calibration run without a detection; how much more it leaves for runs
// not seen (another seed, another day) is the margin's to say. No I/O here.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/fdi/detector.h"
#include "common/util/samples.h"

namespace rfdi {

// The peak |eps_i| of one fault-free run, per joint, and when it came.
struct ResidualPeaks {
  std::string label;  // "seed 3", or the recording's path
  int n = 0;
  std::array<double, kMaxJoints> peak{};
  std::array<double, kMaxJoints> t_peak{};
  int64_t steps = 0;            // steps seen
  int64_t suspended_steps = 0;  // of those, steps with some joint not watched (left out there)
  double duration_s = 0.0;      // time of the last step seen
};

// Collects ResidualPeaks step by step.
class PeakMeter {
 public:
  PeakMeter(std::string label, int n);
  void add(const JointSample& s, const DetectorResult& det, const Detector& detector);
  [[nodiscard]] const ResidualPeaks& peaks() const { return r_; }

 private:
  ResidualPeaks r_;
};

// What a calibration chose.
struct Calibration {
  int n = 0;
  double margin = 0.0;
  std::array<double, kMaxJoints> peak{};   // max over the runs
  std::array<int, kMaxJoints> peak_run{};  // index of the run it came from
  std::array<double, kMaxJoints> mu{};     // margin * peak
};

// Throws std::invalid_argument: no runs, runs of different joint counts, a margin not > 1 or not
// finite, or a peak of 0 (a threshold of 0 is no threshold).
[[nodiscard]] Calibration calibrate(const std::vector<ResidualPeaks>& runs, double margin);

// `x` in as few digits as read back exactly (the fragment's thresholds are margin * peak, exactly).
[[nodiscard]] std::string exact_number(double x);

// The configuration fragment (text protobuf; layered with --config on top of anything, it sets
// detector.mu): a comment block with the figures (`about`: lines saying what was run, each
// written as a comment; the peak per joint of every run; the chosen thresholds), then the field.
[[nodiscard]] std::string fragment_text(const Calibration& c, const std::vector<ResidualPeaks>& runs,
                                        const std::vector<std::string>& about);

}  // namespace rfdi
