// rfdi console in a browser: headless Chromium (tests/browser/check_console.mjs, puppeteer-core)
// against a running realtime system. What the page showed is checked against the recorder's
// report and the supervisor's log: the alert it acknowledged is acknowledged there, by the name
// typed on the page.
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
TEST_F(System, TheFiguresIndexLoadsInChromiumWithoutAnError) {
  ASSERT_TRUE(std::filesystem::exists(browser_dir() + "/node_modules")) << browser_dir() << ": not installed";
  ASSERT_EQ(sim({"--config", "deploy/scenarios/paper_free_swinging.pbtxt", "--record", dir_ + "/run.mcap"},
                dir_ + "/sim.json"),
            0)
      << slurp(dir_ + "/sim.out");
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "figures", dir_ + "/run.mcap", "--out", dir_ + "/figures"},
                            dir_ + "/figures.out"),
                     120s),
            0)
      << slurp(dir_ + "/figures.out");
  const pid_t page = helper({"/usr/bin/env", "node", browser_dir() + "/check_page.mjs",
                             "file://" + dir_ + "/figures/index.html"},
                            dir_ + "/page.out");
  const int status = wait_for(page, 300s);
  const std::string out = slurp(dir_ + "/page.out");
  ASSERT_EQ(status, 0) << out;
  const Json seen = Json::parse(out);
  EXPECT_GE(seen["images"].get<int>(), 5) << out;  // the residual, identification, signature, tracking, timeline
  std::printf("figures page: %s", out.c_str());
}

}  // namespace
}  // namespace rfdi::systest
