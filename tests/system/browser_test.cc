// rfdi console in a browser: headless Chromium (tests/browser/check_console.mjs, puppeteer-core)
// against a running realtime system. What the page showed is checked against the recorder's
// report and the supervisor's log: the alert it acknowledged is acknowledged there, by the name
// typed on the page. And each paper scenario's figures (rfdi figures of its recording) in
// headless Chromium (tests/browser/check_page.mjs).
#include <sstream>

#include "tests/system/harness.h"

namespace rfdi::systest {
namespace {

// Where the fixture `browser` installed tests/browser: browser/ of the build tree, beside rfdi.
std::string browser_dir() { return bin_dir() + "/browser"; }

TEST_F(System, TheBrowserConsoleShowsTheRunAcknowledgesAndSeesAServiceDie) {
  ASSERT_TRUE(std::filesystem::exists(browser_dir() + "/node_modules")) << browser_dir() << ": not installed";
  // The subject is the page, not the pace: Chromium starting on two cores can stall every
  // service for tens of milliseconds, which the default timeouts would take for a lost system
  // and stop the arm (then the injected fault would find it at rest). Seconds of slack, as the
  // sanitized suite gives, in the normal scheduling class; the page's own watch (rfdi console
  // --lost-after, 0.5 s) is unchanged.
  // Long enough for a slow Chromium start; the run ends soon after the test kills the detector.
  const pid_t run = start_run({"--mode", "realtime", "--duration", "300", "--set", "supervisor.apply_responses=false",
                               "--linger", "3", "--set", "dds.service_timeout_ms=2000", "--set",
                               "plant.command_miss_limit=100000", "--set", "realtime.policy=other"},
                              dir_ + "/run.json");
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 300000 steps", 60s)) << slurp(dir_ + "/run.out");
  const int port = 18000 + domain_;
  const pid_t console = helper({rfdi_bin(), "console", "--domain", std::to_string(domain_), "--port",
                                std::to_string(port)},
                               dir_ + "/console.out");
  ASSERT_TRUE(wait_for_log(dir_ + "/console.out", "rfdi console: http://", 30s)) << slurp(dir_ + "/console.out");
  const auto pids = services();
  ASSERT_TRUE(pids.count("detector"));
  const pid_t page = helper({"/usr/bin/env", "node", browser_dir() + "/check_console.mjs",
                             "http://127.0.0.1:" + std::to_string(port) + "/", rfdi_bin(), std::to_string(domain_),
                             std::to_string(pids.at("detector"))},
                            dir_ + "/browser.out");
  const int status = wait_for(page, 480s);
  const std::string out = slurp(dir_ + "/browser.out");
  ASSERT_EQ(status, 0) << out;
  std::printf("browser: %s", out.c_str());
  const Json seen = Json::parse(out.substr(out.rfind("\n{") == std::string::npos ? 0 : out.rfind("\n{") + 1));
  EXPECT_TRUE(seen["errors"].empty()) << seen.dump();
  EXPECT_NE(seen["lost"].get<std::string>().find("detector"), std::string::npos) << seen.dump();

  // The run ends (a service was killed: exit 1) and its report has the alert the page
  // acknowledged, acknowledged; the supervisor logged who did it.
  EXPECT_EQ(wait_for(run, 90s), 1) << slurp(dir_ + "/run.out");
  const uint64_t id = seen["alert"].get<uint64_t>();
  EXPECT_TRUE(wait_for_log(dir_ + "/supervisor.log", "alert " + std::to_string(id) + " acknowledged by browser-test", 1s));
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  bool found = false;
  for (const auto& a : r["alerts"]) {
    if (a["id"].get<uint64_t>() != id) continue;
    found = true;
    EXPECT_TRUE(a["acknowledged"].get<bool>()) << a.dump();
    EXPECT_EQ(a["text"].get<std::string>().rfind("joint 2: fault detected", 0), 0u) << a.dump();
  }
  EXPECT_TRUE(found) << r["alerts"].dump(1);
  // The console still serves after the death, and stops when asked.
  kill(console, SIGTERM);
  EXPECT_EQ(wait_for(console, 10s), 0) << slurp(dir_ + "/console.out");
}

// The figures' index.html (rfdi figures, from a recording of a paper scenario) loads in
// headless Chromium: every figure it shows loads, no request fails, no console error.
// Each paper scenario's figures, from its recording: every detection of the report is marked in
// the residual figure and listed in its data with D[eps] above the threshold it carries, and the
// index.html loads in headless Chromium with every image and no error.
class PaperFigures : public System, public ::testing::WithParamInterface<const char*> {};

TEST_P(PaperFigures, TheIndexLoadsInChromiumWithoutAnErrorAndMarksEveryDetection) {
  ASSERT_TRUE(std::filesystem::exists(browser_dir() + "/node_modules")) << browser_dir() << ": not installed";
  const std::string scenario = std::string("deploy/scenarios/") + GetParam() + ".pbtxt";
  ASSERT_EQ(sim({"--config", scenario, "--record", dir_ + "/run.mcap"}, dir_ + "/sim.json"), 0)
      << slurp(dir_ + "/sim.out");
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "figures", dir_ + "/run.mcap", "--out", dir_ + "/figures"},
                            dir_ + "/figures.out"),
                     120s),
            0)
      << slurp(dir_ + "/figures.out");
  const Json report = Json::parse(slurp(dir_ + "/sim.json"));
  ASSERT_EQ(report["detections"].size(), 2u) << report["detections"].dump();
  const std::string gp = slurp(dir_ + "/figures/residual.gp");
  for (const auto& d : report["detections"]) {
    EXPECT_NE(gp.find("set arrow from " + d["t_s"].dump() + ", graph 0"), std::string::npos) << d.dump();
  }
  std::istringstream rows(slurp(dir_ + "/figures/detections.dat"));
  int listed = 0;
  for (std::string line; std::getline(rows, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    int joint = 0;
    long long k = 0;
    double t = 0, dz = 0, mu = 0;
    ASSERT_TRUE(static_cast<bool>(f >> joint >> k >> t >> dz >> mu)) << line;
    EXPECT_GT(dz, mu) << line;
    ++listed;
  }
  EXPECT_EQ(listed, 2);
  const pid_t page = helper({"/usr/bin/env", "node", browser_dir() + "/check_page.mjs",
                             "file://" + dir_ + "/figures/index.html"},
                            dir_ + "/page.out");
  const int status = wait_for(page, 300s);
  const std::string out = slurp(dir_ + "/page.out");
  ASSERT_EQ(status, 0) << out;
  const Json seen = Json::parse(out);
  EXPECT_GE(seen["images"].get<int>(), 5) << out;  // the residual, identification, signature, tracking, timeline
  std::printf("figures page of %s: %s", GetParam(), out.c_str());
}

INSTANTIATE_TEST_SUITE_P(Paper, PaperFigures,
                         ::testing::Values("paper_free_swinging", "paper_ramp", "paper_saturated"));

}  // namespace
}  // namespace rfdi::systest
