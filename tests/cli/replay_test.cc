// `rfdi replay`, run as a real process, against independent truths: the report `rfdi sim` wrote
// when it recorded (in its file and as the recording's report.json), and fresh `rfdi sim` runs
// with the replay's settings. Advisory runs move the arm whatever the estimators decide, so a
// replay with other estimator settings must equal a fresh run with them, bit for bit; applied
// runs part where the first differing command takes effect, which the replay must say.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common/record/mcap_reader.h"

#include "tests/cli/run_rfdi.h"

namespace {

using rfdi::clitest::Result;
using rfdi::clitest::rfdi;
using rfdi::clitest::read_file;

using Json = nlohmann::ordered_json;

// A report's text up to its "timing" (what two runs of the same steps share, byte for byte).
std::string before_timing(const std::string& report) {
  const size_t at = report.find("\n  \"timing\"");
  EXPECT_NE(at, std::string::npos) << report.substr(0, 200);
  return report.substr(0, at);
}

// The recording's attachment `name`.
std::string attachment(const std::string& path, const std::string& name) {
  const rfdi::mcap::Scan s = rfdi::mcap::scan_file(path);
  for (const auto& a : s.attachments) {
    if (a.name == name) return a.data;
  }
  ADD_FAILURE() << path << " has no attachment " << name;
  return "";
}

class ReplayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/rfdi-replay-test-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::system(("rm -rf " + dir_).c_str()); }

  // rfdi sim ARGS --record DIR/NAME.mcap --report DIR/NAME.json [--trace DIR/NAME.csv].
  void record(const std::string& name, const std::string& args, bool trace = false) {
    const Result r = rfdi("sim " + args + " --record " + path(name + ".mcap") + " --report " +
                          path(name + ".json") + (trace ? " --trace " + path(name + ".csv") : ""));
    ASSERT_EQ(r.status, 0) << r.output;
  }
  // rfdi replay DIR/REC.mcap ARGS --report DIR/OUT.json: the exit status and the output.
  Result replay(const std::string& rec, const std::string& out, const std::string& args = "") {
    return rfdi("replay " + path(rec + ".mcap") + " " + args + " --report " + path(out + ".json"));
  }
  [[nodiscard]] std::string path(const std::string& name) const { return dir_ + "/" + name; }
  [[nodiscard]] Json report(const std::string& name) const {
    return Json::parse(read_file(path(name + ".json")));
  }
  std::string dir_;
};

TEST_F(ReplayTest, PaperScenariosGiveTheirRecordedReportBitForBit) {
  for (const char* scenario : {"paper_free_swinging", "paper_ramp", "paper_saturated"}) {
    SCOPED_TRACE(scenario);
    const std::string config = std::string("--config deploy/scenarios/") + scenario + ".pbtxt";
    record("rec", config);
    const Result r = replay("rec", "replayed");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("the report equals the recording's report.json"), std::string::npos)
        << r.output;
    // Byte for byte up to "timing": the report rfdi sim wrote, and the one in the recording.
    const std::string replayed = read_file(path("replayed.json"));
    EXPECT_EQ(before_timing(replayed), before_timing(read_file(path("rec.json"))));
    EXPECT_EQ(before_timing(replayed), before_timing(attachment(path("rec.mcap"), "report.json")));
    const Json j = report("replayed");
    EXPECT_EQ(j["detections"].size(), 2u) << j["detections"].dump();
    const Json& x = j["replay"];
    EXPECT_EQ(x["settings"], "recorded");
    EXPECT_EQ(x["matches_recorded_report"], true);
    EXPECT_EQ(x["complete_recording"], true);
    EXPECT_EQ(x["steps_replayed"], 60000);
    EXPECT_EQ(x["steps_cut_off"], 0);
    // Every step's residual and signature as the run computed them.
    EXPECT_EQ(x["residuals_equal"]["compared"], 60000);
    EXPECT_EQ(x["residuals_equal"]["equal"], 60000);
    EXPECT_EQ(x["signatures_equal"]["equal"], 60000);
    EXPECT_TRUE(x["divergence"].is_null()) << x.dump();
  }
}

TEST_F(ReplayTest, OtherEstimatorSettingsGiveWhatAFreshAdvisoryRunGives) {
  const std::string config = "--config deploy/scenarios/paper_saturated.pbtxt";
  record("rec", config);
  const std::string sets =
      "--set detector.mu=0.025,0.009 --set identifier.start=ALWAYS "
      "--set supervisor.classifier.settle_s=0.05";
  const Result r = replay("rec", "replayed", sets);
  ASSERT_EQ(r.status, 0) << r.output;
  const Result fresh = rfdi("sim " + config + " " + sets + " --report " + path("fresh.json"));
  ASSERT_EQ(fresh.status, 0) << fresh.output;
  EXPECT_EQ(before_timing(read_file(path("replayed.json"))), before_timing(read_file(path("fresh.json"))));
  const Json j = report("replayed");
  EXPECT_NE(j["detections"], report("rec")["detections"]) << "the thresholds changed nothing?";
  const Json& x = j["replay"];
  EXPECT_EQ(x["settings"], "changed");
  EXPECT_EQ(x["changed_fields"],
            Json::array({"detector.mu", "identifier.start", "supervisor.classifier.settle_s"}));
  EXPECT_TRUE(x["matches_recorded_report"].is_null());
  EXPECT_TRUE(x["divergence"].is_null()) << "advisory: the arm never depended on the decisions";
  // eps does not depend on the thresholds; the signature does on when the observer starts.
  EXPECT_EQ(x["residuals_equal"]["equal"], 60000);
  EXPECT_LT(x["signatures_equal"]["equal"].get<int>(), 60000);
}

// The trace's rows (t and the torque columns) as text.
std::vector<std::string> torque_columns(const std::string& csv) {
  std::vector<std::string> rows;
  std::stringstream in(csv);
  std::string line;
  std::getline(in, line);  // header: t,q1,q2,dq1,dq2,tau1,tau2,...
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) cells.push_back(c);
    rows.push_back(cells.size() > 6 ? cells[5] + "," + cells[6] : line);
  }
  return rows;
}

TEST_F(ReplayTest, AppliedResponsesThatDivergeAreSaidFromWhereTheArmsPart) {
  const std::string config = "--config deploy/scenarios/accommodation.pbtxt";
  record("rec", config, true);
  // Other thresholds: the saturation is detected at another step, the responses come at others.
  const std::string sets = "--set detector.mu=0.06,0.02";
  const Result r = replay("rec", "replayed", sets);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("WARNING"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("replayed steps measure an arm that followed the recorded run's"),
            std::string::npos) << r.output;
  const Json d = report("replayed")["replay"]["divergence"];
  ASSERT_FALSE(d.is_null());
  const int64_t from = d["from_step"].get<int64_t>();
  EXPECT_EQ(d["steps_after"].get<int64_t>(), 50000 - from);
  // The independent truth: a fresh run with those settings. Its torque first differs from the
  // recorded run's exactly where the first differing command takes effect.
  const Result fresh = rfdi("sim " + config + " " + sets + " --trace " + path("fresh.csv") +
                            " --report " + path("fresh.json"));
  ASSERT_EQ(fresh.status, 0) << fresh.output;
  const auto a = torque_columns(read_file(path("rec.csv")));
  const auto b = torque_columns(read_file(path("fresh.csv")));
  ASSERT_EQ(a.size(), 50000u);
  ASSERT_EQ(b.size(), 50000u);
  size_t first = 0;
  while (first < a.size() && a[first] == b[first]) ++first;
  EXPECT_EQ(static_cast<int64_t>(first), from) << d.dump();
  // Up to there the replay decided as the fresh run did: the same detections and responses
  // before it.
  const auto before = [&](const Json& list, const char* t) {
    Json out = Json::array();
    for (const auto& e : list) {
      if (e[t].get<double>() < from * 1e-3 - 1e-9) out.push_back(e);
    }
    return out;
  };
  const Json rep = report("replayed"), fr = report("fresh");
  EXPECT_EQ(before(rep["detections"], "t_s"), before(fr["detections"], "t_s"));
  EXPECT_EQ(before(rep["responses"], "t_s"), before(fr["responses"], "t_s"));
  // Replayed with its own settings the applied run is its own report again.
  const Result own = replay("rec", "own");
  ASSERT_EQ(own.status, 0) << own.output;
  EXPECT_EQ(before_timing(read_file(path("own.json"))), before_timing(read_file(path("rec.json"))));
  EXPECT_TRUE(report("own")["replay"]["divergence"].is_null());
}

TEST_F(ReplayTest, SettingsThatMadeTheMeasurementsCannotChange) {
  record("rec", "--duration 2");
  for (const auto& [args, named] : std::vector<std::pair<std::string, std::string>>{
           {"--set plant.sensors.noise_scale=2", "plant.sensors.noise_scale (set by --set"},
           {"--set controller.kp=100,50", "controller.kp (set by --set"},
           {"--set run.seed=7", "run.seed"},
           {"--set robot.p1=2", "robot.p1"},
           {"--set plant.mismatch.fs1=1.2", "plant.mismatch.fs1"}}) {
    const Result r = replay("rec", "x", args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find("cannot change in replay"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(named), std::string::npos) << args << "\n" << r.output;
  }
  // Faults from a file: the file and its line are named.
  const std::string faults = path("faults.pbtxt");
  std::ofstream(faults) << "# another fault\nfaults { joint: 2 type: RAMP onset_s: 1 }\n";
  const Result f = replay("rec", "x", "--config " + faults);
  EXPECT_EQ(f.status, 2) << f.output;
  EXPECT_NE(f.output.find("faults (set by " + faults + ":2)"), std::string::npos) << f.output;
  // Several at once: each named. What does nothing offline is let through.
  const Result two = replay("rec", "x", "--set plant.substeps=16 --set controller.amplitude=0.5");
  EXPECT_NE(two.output.find("plant.substeps"), std::string::npos) << two.output;
  EXPECT_NE(two.output.find("controller.amplitude"), std::string::npos) << two.output;
  const Result ok = replay("rec", "x", "--set dds.domain=7 --set run.mode=realtime");
  EXPECT_EQ(ok.status, 0) << ok.output;
}

TEST_F(ReplayTest, WhatIsNotARecordingIsBadInput) {
  std::ofstream(path("text.mcap")) << "not a recording\n";
  const Result a = replay("text", "x");
  EXPECT_EQ(a.status, 2) << a.output;
  EXPECT_NE(a.output.find(path("text.mcap")), std::string::npos) << a.output;
  const Result b = replay("missing", "x");
  EXPECT_EQ(b.status, 2) << b.output;
  record("rec", "--duration 0.5");
  // The report must not replace the recording it reads.
  const Result c = rfdi("replay " + path("rec.mcap") + " --report " + path("rec.mcap"));
  EXPECT_EQ(c.status, 2) << c.output;
  EXPECT_NE(c.output.find("is the recording being replayed"), std::string::npos) << c.output;
  const Result d = replay("rec", "x", "--set detector.muu=1");
  EXPECT_EQ(d.status, 2) << d.output;
  EXPECT_NE(d.output.find("has no field 'muu'"), std::string::npos) << d.output;
}

TEST_F(ReplayTest, ACutRecordingReplaysUpToWhereItStopsAndSaysSo) {
  record("rec", "--config deploy/scenarios/paper_free_swinging.pbtxt");
  // Cut as a killed run leaves it: at an arbitrary byte well into the run (after joint 1's fault).
  const std::string whole = read_file(path("rec.mcap"));
  const size_t cut = whole.size() * 6 / 10 + 12345;
  std::ofstream(path("cut.mcap"), std::ios::binary) << whole.substr(0, cut);
  const Result r = replay("cut", "cut_replayed");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("the recording is cut off"), std::string::npos) << r.output;
  const Json j = report("cut_replayed");
  const Json& x = j["replay"];
  EXPECT_EQ(x["complete_recording"], false);
  EXPECT_TRUE(x["matches_recorded_report"].is_null());
  const int64_t steps = x["steps_replayed"].get<int64_t>();
  EXPECT_GT(steps, 30000);
  EXPECT_LT(steps, 40000);
  EXPECT_EQ(j["steps"], steps);
  EXPECT_EQ(x["residuals_equal"]["equal"], steps);
  // What it replayed is what the whole run did up to there: joint 1's detection, not joint 2's.
  const Json full = report("rec");
  ASSERT_EQ(j["detections"].size(), 1u) << j["detections"].dump();
  EXPECT_EQ(j["detections"][0], full["detections"][0]);
  EXPECT_EQ(j["diagnoses"][0], full["diagnoses"][0]);
}

}  // namespace
