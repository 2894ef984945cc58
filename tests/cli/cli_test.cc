// The rfdi command line, run as a real process: bad input exits 2 with a message naming it, and
// loses nothing; good input writes a complete report.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "tests/cli/run_rfdi.h"

namespace {

using rfdi::clitest::Result;
using rfdi::clitest::rfdi;
using rfdi::clitest::read_file;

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
  // CLI11 lets NaN through its range checks; the configuration names it (it silently ran 60 s).
  expect_bad("sim --duration nan", "--duration 'run.duration_s=nan': run.duration_s: expected a "
                                   "finite number, got nan");
  expect_bad("sim --noise-scale nan", "plant.sensors.noise_scale: expected a finite number");
  expect_bad("sim --set run.dt_s=1e-9", "run.dt_s: expected a value in [1e-05, 0.01]");
}

TEST(Cli, FlagNumbersKeepEveryDigit) {
  // --noise-scale 1e-7 became 0 (six decimals). Here 1e-7 x 100 counts of a 1-count encoder
  // behind a 0.001 gear is 0.0628 rad of noise, over the 0.01 rad bound; 0 would pass.
  expect_bad("sim --noise-scale 1e-7 --set plant.sensors.noise_counts=100 --set "
             "plant.sensors.encoder_counts=1 --set plant.sensors.gear_ratio=0.001,0.001",
             "noise_scale x noise_counts is 0.0628319 rad");
}

TEST(Cli, BadFilesNameFileAndLine) {
  const std::string malformed = temp_file("malformed.pbtxt", "detector {\n  beta: \n");
  expect_bad("sim --config " + malformed, malformed + ":");
  const std::string unknown = temp_file("unknown.pbtxt", "run { scenario: \"x\" }\nfoo: 1\n");
  expect_bad("sim --config " + unknown, unknown + ":2:");
  const std::string bad_enum = temp_file("enum.pbtxt", "faults { joint: 1 type: WOBBLY }\n");
  expect_bad("sim --config " + bad_enum, "WOBBLY");
  const std::string range = temp_file("range.pbtxt", "\n\ndetector { beta: -1 }\n");
  expect_bad("sim --config " + range, range + ":3: detector.beta: expected a value in (0, 1e+06]");
}

TEST(Cli, ReportIsWholeOrAbsent) {
  // An output that cannot be written is bad input: refused before the run.
  const Result bad = rfdi("sim --duration 0.1 --report /nonexistent-dir/r.json");
  EXPECT_EQ(bad.status, 2) << bad.output;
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

TEST(Cli, SummaryRejectsWhatIsNotAReport) {
  // It aborted on a file holding [] (a JSON exception nobody caught).
  for (const char* text : {"[]", "{}", "{\"scenario\": 1}", "7", "{\"scenario\": \"x\", "
                           "\"detections\": [{\"joint\": \"one\"}], \"diagnoses\": [], "
                           "\"identification\": [], \"false_alarms\": []}"}) {
    const std::string path = temp_file("not_a_report.json", text);
    const Result r = rfdi("summary " + path);
    EXPECT_EQ(r.status, 2) << text << "\n" << r.output;
    EXPECT_NE(r.output.find(path + ": not an rfdi report"), std::string::npos) << r.output;
  }
  const Result bad = rfdi("summary " + temp_file("broken.json", "{\"scenario\": "));
  EXPECT_EQ(bad.status, 2) << bad.output;
}

TEST(Cli, ReportAndTraceMustBeDifferentWritableFiles) {
  const std::string same = testing::TempDir() + "/same.out";
  std::remove(same.c_str());
  expect_bad("sim --duration 0.1 --report " + same + " --trace " + same, "are the same file");
  // Also through a symlink to it.
  const std::string link = testing::TempDir() + "/same.link";
  std::remove(link.c_str());
  ASSERT_EQ(symlink(same.c_str(), link.c_str()), 0);
  expect_bad("sim --duration 0.1 --report " + same + " --trace " + link, "are the same file");
  expect_bad("sim --duration 0.1 --report " + testing::TempDir(), "is a directory");
  std::remove(link.c_str());
  struct stat st {};
  EXPECT_NE(stat(same.c_str(), &st), 0) << "nothing ran, nothing was written";
}

// A fifo is written through (read here by the test), never replaced by a regular file, as
// /dev/null was; a symlink is followed, its regular target replaced whole and the link kept.
TEST(Cli, OutputsThroughFifosAndSymlinks) {
  const std::string dir = testing::TempDir() + "/outputs";
  std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
  const std::string fifo = dir + "/report.fifo";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  const std::string target = dir + "/trace.csv", link = dir + "/trace.link";
  std::ofstream(target) << "old\n";
  ASSERT_EQ(symlink("trace.csv", link.c_str()), 0);  // relative, as ln -s makes it
  const std::string dangling = dir + "/new.link";
  ASSERT_EQ(symlink("new.csv", dangling.c_str()), 0);

  // The reader holds the fifo open before the run (without waiting for a writer) and gives up
  // after 60 s without data: if the fifo were replaced, it would wait on the old one forever.
  std::string from_fifo;
  const int rd = open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(rd, 0);
  std::thread reader([&] {
    char chunk[65536];
    for (;;) {
      pollfd pfd{rd, POLLIN, 0};
      if (poll(&pfd, 1, 60000) <= 0) break;  // timed out: nothing came through the fifo
      const ssize_t got = read(rd, chunk, sizeof chunk);
      if (got > 0) {
        from_fifo.append(chunk, static_cast<size_t>(got));
      } else if (got == 0 || errno != EAGAIN) {
        break;  // the writer closed (Linux reports no hang-up before a writer came)
      }
    }
    close(rd);
  });
  const Result r = rfdi("sim --duration 2 --fault joint=1,type=free_swinging,onset=1 --report " +
                        fifo + " --trace " + link);
  reader.join();
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_FALSE(from_fifo.empty()) << "nothing came through the fifo";
  const auto report = nlohmann::json::parse(from_fifo);
  EXPECT_EQ(report["steps"], 2000);
  struct stat st {};
  ASSERT_EQ(lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the fifo was replaced";
  ASSERT_EQ(lstat(link.c_str(), &st), 0);
  EXPECT_TRUE(S_ISLNK(st.st_mode)) << "the symlink was replaced";
  ASSERT_EQ(lstat(target.c_str(), &st), 0);
  EXPECT_TRUE(S_ISREG(st.st_mode));
  std::ifstream trace(target);
  std::string header;
  std::getline(trace, header);
  EXPECT_EQ(header.rfind("t,q1,q2,", 0), 0u) << header;
  int rows = 0;
  for (std::string line; std::getline(trace, line);) ++rows;
  EXPECT_EQ(rows, 2000);

  // A dangling link creates its target; the link stays. No temporary file is left anywhere.
  const Result d = rfdi("sim --duration 0.5 --report " + dangling);
  ASSERT_EQ(d.status, 0) << d.output;
  ASSERT_EQ(lstat(dangling.c_str(), &st), 0);
  EXPECT_TRUE(S_ISLNK(st.st_mode));
  ASSERT_EQ(stat((dir + "/new.csv").c_str(), &st), 0);
  EXPECT_TRUE(S_ISREG(st.st_mode));
  const Result ls = rfdi("summary " + dir + "/new.csv");
  EXPECT_EQ(ls.status, 0) << ls.output;
  FILE* p = popen(("ls " + dir).c_str(), "r");
  char buf[4096];
  const size_t n = fread(buf, 1, sizeof buf, p);
  pclose(p);
  EXPECT_EQ(std::string(buf, n).find(".tmp"), std::string::npos) << std::string(buf, n);
}

}  // namespace
