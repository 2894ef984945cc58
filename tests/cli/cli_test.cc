// The rfdi command line, run as a real process: bad input exits 2 with a message naming it, and
// loses nothing; good input writes a complete report.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace {

struct Result {
  int status;
  std::string output;
};

Result rfdi(const std::string& args) {
  const char* bin = std::getenv("RFDI_BIN");
  const std::string cmd = std::string(bin ? bin : "build/rfdi") + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

std::string temp_file(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

void expect_bad(const std::string& args, const std::string& message) {
  const Result r = rfdi(args);
  EXPECT_EQ(r.status, 2) << args << "\n" << r.output;
  EXPECT_NE(r.output.find(message), std::string::npos) << args << "\n" << r.output;
}

TEST(Cli, BadFlagsAndValues) {
  expect_bad("sim --bogus", "bogus");
  expect_bad("sim --config /nonexistent.pbtxt", "/nonexistent.pbtxt");
  expect_bad("sim --duration -3", "--duration");
  expect_bad("sim --set detector.muu=1", "has no field 'muu'");
  expect_bad("sim --set detector.beta=nan", "detector.beta: expected a finite number, got nan");
  expect_bad("sim --set detector.mu=0.1", "detector.mu: expected 2 values");
  expect_bad("sim --fault joint=1,type=wobbly", "unknown fault type 'wobbly'");
  expect_bad("sim --fault joint=5,type=ramp", "faults[0].joint: expected a joint in 1..2, got 5");
  expect_bad("sim --model-mismatch p9=1.1", "NAME one of p1 p2 p3 fd1 fd2 fs1 fs2");
  expect_bad("sim --model-mismatch p1=-1", "plant.mismatch.p1");
}

TEST(Cli, BadFilesNameFileAndLine) {
  const std::string malformed = temp_file("malformed.pbtxt", "detector {\n  beta: \n");
  expect_bad("sim --config " + malformed, malformed + ":");
  const std::string unknown = temp_file("unknown.pbtxt", "run { scenario: \"x\" }\nfoo: 1\n");
  expect_bad("sim --config " + unknown, unknown + ":2:");
  const std::string bad_enum = temp_file("enum.pbtxt", "faults { joint: 1 type: WOBBLY }\n");
  expect_bad("sim --config " + bad_enum, "WOBBLY");
  const std::string range = temp_file("range.pbtxt", "\n\ndetector { beta: -1 }\n");
  expect_bad("sim --config " + range, range + ":3: detector.beta: expected a value in (0, inf]");
}

TEST(Cli, ReportIsWholeOrAbsent) {
  const Result bad = rfdi("sim --duration 0.1 --report /nonexistent-dir/r.json");
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_NE(bad.output.find("/nonexistent-dir/r.json"), std::string::npos) << bad.output;

  const std::string path = testing::TempDir() + "/report.json";
  const Result ok = rfdi("sim --duration 2 --fault joint=1,type=free_swinging,onset=1 --report " + path);
  ASSERT_EQ(ok.status, 0) << ok.output;
  std::ifstream in(path);
  const auto r = nlohmann::json::parse(in);
  for (const char* key : {"report_version", "scenario", "mode", "seed", "dt_s", "duration_s",
                          "steps", "faults", "detections", "false_alarms", "identification",
                          "diagnoses", "responses", "alerts", "tracking_rms_error_rad", "timing"}) {
    EXPECT_TRUE(r.contains(key)) << key;
  }
  EXPECT_EQ(r["steps"], 2000);
  EXPECT_EQ(r["faults"][0]["type"], "free_swinging");
  EXPECT_EQ(r["detections"].size(), 1u);
}

}  // namespace
