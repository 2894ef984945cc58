// `rfdi calibrate`, run as a real process: the thresholds it writes are the margin times the
// largest fault-free residual that a second computation finds (`rfdi sim --trace` of each seed,
// its eps columns); with them, fault-free runs of seeds it never saw detect nothing, and the
// paper scenarios still detect every fault, each sooner than with the seed's thresholds. A
// recording with a fault in it is refused, named.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli/run_rfdi.h"

namespace {

using rfdi::clitest::Result;
using rfdi::clitest::rfdi;
using rfdi::clitest::read_file;

using Json = nlohmann::json;

// The largest |eps_i| of a trace (columns eps1, eps2 by the header).
std::vector<double> trace_peaks(const std::string& csv) {
  std::stringstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) header.push_back(c);
  const size_t e1 = std::find(header.begin(), header.end(), "eps1") - header.begin();
  EXPECT_LT(e1 + 1, header.size());
  std::vector<double> peak(2, 0.0);
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) cells.push_back(c);
    for (int i = 0; i < 2; ++i) peak[i] = std::max(peak[i], std::abs(std::stod(cells[e1 + i])));
  }
  return peak;
}

// detector.mu of a fragment (its one non-comment line "  mu: [a, b]").
std::vector<double> fragment_mu(const std::string& text) {
  const size_t at = text.find("\n  mu: [");
  EXPECT_NE(at, std::string::npos) << text;
  std::vector<double> mu;
  std::stringstream s(text.substr(at + 8, text.find(']', at) - at - 8));
  for (std::string v; std::getline(s, v, ',');) mu.push_back(std::stod(v));
  return mu;
}

class CalibrateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/rfdi-calibrate-test-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::system(("rm -rf " + dir_).c_str()); }
  [[nodiscard]] std::string path(const std::string& name) const { return dir_ + "/" + name; }
  [[nodiscard]] Json sim(const std::string& args) const {
    const Result r = rfdi("sim " + args + " --report " + path("r.json"));
    EXPECT_EQ(r.status, 0) << args << "\n" << r.output;
    return Json::parse(read_file(path("r.json")));
  }
  std::string dir_;
};

TEST_F(CalibrateTest, ThresholdsAreTheMarginTimesThePeaksASecondComputationFinds) {
  const std::string frag = path("mu.pbtxt");
  // Seeds 11..14 of 20 s fault-free runs (the defaults: the seed's trajectory, no fault).
  const Result c = rfdi("calibrate --set run.seed=11 --set run.duration_s=20 --seeds 4 "
                        "--margin 1.5 --out " + frag);
  ASSERT_EQ(c.status, 0) << c.output;
  for (const char* figure : {"seed 11:", "seed 14:", "x margin 1.5 = mu", "advisory"}) {
    EXPECT_NE(c.output.find(figure), std::string::npos) << figure << "\n" << c.output;
  }
  const std::vector<double> mu = fragment_mu(read_file(frag));
  ASSERT_EQ(mu.size(), 2u);
  // The second computation: rfdi sim of each seed, advisory, its trace's eps columns.
  std::vector<double> peak(2, 0.0);
  for (int seed = 11; seed <= 14; ++seed) {
    const std::string trace = path("t" + std::to_string(seed) + ".csv");
    const Result r = rfdi("sim --seed " + std::to_string(seed) + " --duration 20 --set "
                          "supervisor.apply_responses=false --report /dev/null --trace " + trace);
    ASSERT_EQ(r.status, 0) << r.output;
    const auto p = trace_peaks(read_file(trace));
    for (int i = 0; i < 2; ++i) peak[i] = std::max(peak[i], p[i]);
  }
  for (int i = 0; i < 2; ++i) {
    ASSERT_GT(peak[i], 0.0);
    // The trace prints 9 significant digits.
    EXPECT_NEAR(mu[i], 1.5 * peak[i], 1.5 * peak[i] * 1e-8) << "joint " << i + 1;
    EXPECT_LT(mu[i], i == 0 ? 0.0375 : 0.0132) << "tighter than the seed's thresholds";
  }
  // The fragment loads over the defaults and over a scenario; fault-free seeds it never saw
  // raise nothing with it (60 s each, applied responses as the defaults have them).
  for (int seed : {1, 2, 3, 4}) {
    const Json r = sim("--seed " + std::to_string(seed) + " --config " + frag);
    EXPECT_EQ(r["detections"].size(), 0u) << seed << ": " << r["detections"].dump();
    EXPECT_EQ(r["false_alarms"].size(), 0u) << seed << ": " << r["false_alarms"].dump();
  }
  // The paper scenarios: every fault still detected, each sooner than with the seed's thresholds
  // (46-94 ms against 58-129 ms from the onset, on these seeds).
  for (const char* scenario : {"paper_free_swinging", "paper_ramp", "paper_saturated"}) {
    const std::string config = std::string("--config deploy/scenarios/") + scenario + ".pbtxt";
    const Json seed = sim(config);
    const Json cal = sim(config + " --config " + frag);
    ASSERT_EQ(seed["detections"].size(), 2u) << scenario;
    ASSERT_EQ(cal["detections"].size(), 2u) << scenario << ": " << cal["detections"].dump();
    EXPECT_EQ(cal["false_alarms"].size(), 0u) << scenario << ": " << cal["false_alarms"].dump();
    for (int j = 0; j < 2; ++j) {
      EXPECT_EQ(cal["detections"][j]["joint"], seed["detections"][j]["joint"]);
      EXPECT_LT(cal["detections"][j]["delay_ms"].get<double>(),
                seed["detections"][j]["delay_ms"].get<double>())
          << scenario << " joint " << j + 1;
    }
  }
}

TEST_F(CalibrateTest, AFaultFreeRecordingGivesWhatItsRunGives) {
  const std::string rec = path("ff.mcap");
  const Result r = rfdi("sim --seed 5 --duration 10 --set supervisor.apply_responses=false "
                        "--report /dev/null --record " + rec);
  ASSERT_EQ(r.status, 0) << r.output;
  const Result a = rfdi("calibrate " + rec + " --margin 2 --out " + path("a.pbtxt"));
  ASSERT_EQ(a.status, 0) << a.output;
  const Result b = rfdi("calibrate --set run.seed=5 --set run.duration_s=10 --seeds 1 --margin 2 "
                        "--out " + path("b.pbtxt"));
  ASSERT_EQ(b.status, 0) << b.output;
  EXPECT_EQ(fragment_mu(read_file(path("a.pbtxt"))), fragment_mu(read_file(path("b.pbtxt"))));
  // Without --out the fragment itself goes to stdout, its figures as comments.
  const Result c = rfdi("calibrate " + rec + " --margin 2");
  ASSERT_EQ(c.status, 0) << c.output;
  EXPECT_EQ(c.output, read_file(path("a.pbtxt")));
}

TEST_F(CalibrateTest, FaultsAndBadFlagsAreRefusedNamed) {
  const std::string rec = path("faulty.mcap");
  const Result r = rfdi("sim --duration 3 --fault joint=2,type=locked,onset=1 --report /dev/null "
                        "--record " + rec);
  ASSERT_EQ(r.status, 0) << r.output;
  const Result a = rfdi("calibrate " + rec);
  EXPECT_EQ(a.status, 2) << a.output;
  EXPECT_NE(a.output.find(rec + ": a recording with a fault in it (joint 2 locked at 1.000 s"),
            std::string::npos) << a.output;
  const Result b = rfdi("calibrate --config deploy/scenarios/paper_ramp.pbtxt --seeds 1");
  EXPECT_EQ(b.status, 2) << b.output;
  EXPECT_NE(b.output.find("deploy/scenarios/paper_ramp.pbtxt:"), std::string::npos) << b.output;
  EXPECT_NE(b.output.find("calibration needs fault-free runs"), std::string::npos) << b.output;
  const Result c = rfdi("calibrate --margin 0.9 --seeds 1");
  EXPECT_EQ(c.status, 2) << c.output;
  EXPECT_NE(c.output.find("--margin"), std::string::npos) << c.output;
  std::ofstream(path("x.mcap")) << "no\n";
  const Result d = rfdi("calibrate " + path("x.mcap"));
  EXPECT_EQ(d.status, 2) << d.output;
}

}  // namespace
