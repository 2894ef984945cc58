// The seed experiments' targets, checked on a report from either the in-process simulation
// (scenario_test) or the distributed system (system_test): both joints detected, no false
// alarm, identification within 5 % relative RMS error, a first diagnosis within 1 s of the
// detection and `cls` as the final class. `last` (optional) receives each joint's last diagnosis.
#pragma once

#include <gtest/gtest.h>

#include <map>
#include <string>

namespace rfdi::test {

template <typename Json>
void expect_paper_targets(const Json& r, const std::string& cls, std::map<int, Json>* last = nullptr) {
  ASSERT_EQ(r["detections"].size(), 2u) << r["detections"].dump();
  EXPECT_TRUE(r["false_alarms"].empty()) << r["false_alarms"].dump();
  std::map<int, double> detected_at;
  for (const auto& d : r["detections"]) {
    detected_at[d["joint"]] = d["t_s"];
    EXPECT_GE(d["delay_ms"].template get<double>(), 0.0);
  }
  ASSERT_EQ(detected_at.size(), 2u);

  ASSERT_EQ(r["identification"].size(), 2u);
  for (const auto& w : r["identification"]) {
    ASSERT_TRUE(w["relative_rms_error"].is_number()) << w.dump();
    EXPECT_LE(w["relative_rms_error"].template get<double>(), 0.05) << w.dump();
  }

  std::map<int, Json> first, final_diag;
  for (const auto& d : r["diagnoses"]) {
    const int j = d["joint"];
    if (!first.count(j)) first[j] = d;
    final_diag[j] = d;
  }
  for (int j = 1; j <= 2; ++j) {
    ASSERT_TRUE(first.count(j)) << "joint " << j << " never diagnosed";
    EXPECT_LE(first[j]["t_s"].template get<double>() - detected_at[j], 1.0) << first[j].dump();
    EXPECT_EQ(final_diag[j]["class"], cls) << final_diag[j].dump();
  }
  if (last != nullptr) *last = final_diag;
}

}  // namespace rfdi::test
