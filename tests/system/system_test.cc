// The distributed system, started for real: `rfdi run` and its six services over Fast DDS, each
// test on its own domain. Every test checks afterwards that no service outlived the run and that
// no Fast DDS shared-memory file was left behind (the tests run one at a time: RUN_SERIAL).
#include <gtest/gtest.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "services/rfdi/shm.h"
#include "tests/common/paper_targets.h"

#include "tests/system/harness.h"

namespace {

using namespace rfdi::systest;

// --- lockstep equals sim ----------------------------------------------------------------------

class LockstepMatchesSim : public System, public ::testing::WithParamInterface<const char*> {};

TEST_P(LockstepMatchesSim, SameReportAsTheInProcessSimulation) {
  const std::string scenario = std::string("deploy/scenarios/") + GetParam() + ".pbtxt";
  const int status = wait_for(start_run({"--config", scenario}, dir_ + "/run.json"), 400s);
  ASSERT_EQ(status, 0) << slurp(dir_ + "/run.out");
  ASSERT_EQ(sim({"--config", scenario}, dir_ + "/sim.json"), 0);
  const Json run = Json::parse(slurp(dir_ + "/run.json"));
  const Json in_process = Json::parse(slurp(dir_ + "/sim.json"));
  EXPECT_EQ(run["mode"], "lockstep");
  EXPECT_TRUE(run["timing"]["complete"].get<bool>());
  EXPECT_TRUE(run["timing"]["step_period_us"]["p50"].is_number());
  EXPECT_FALSE(run["detections"].empty() && run["faults"].size() > 0u);
  const Json a = without_run_fields(run), b = without_run_fields(in_process);
  EXPECT_EQ(a, b) << first_difference(a, b);
}

// paper_ramp runs through a discovery server instead (DiscoveryServerRunMatchesSim, the same
// check): each paper scenario once in the suite.
INSTANTIATE_TEST_SUITE_P(Scenarios, LockstepMatchesSim,
                         ::testing::Values("paper_free_swinging", "paper_saturated", "accommodation"));

// Over UDP only, discovery through a Fast DDS discovery server (deploy/dds/udp.xml, the several-
// hosts profile, pointed at a server of the test's own on loopback): the same report as in
// process, and the server survives the run (it once crashed on a type object rfdi announced).
TEST_F(System, DiscoveryServerRunMatchesSim) {
  const int port = 21000 + domain_;
  std::string xml = slurp("deploy/dds/udp.xml");
  const std::string from = "<port>11811</port>";
  const auto at = xml.find(from);
  ASSERT_NE(at, std::string::npos);
  xml.replace(at, from.size(), "<port>" + std::to_string(port) + "</port>");
  const std::string profile = dir_ + "/udp.xml";
  std::ofstream(profile) << xml;
  const pid_t server = helper({"/usr/bin/fast-discovery-server", "-i", "0", "-l", "127.0.0.1", "-p",
                               std::to_string(port)},
                              dir_ + "/server.out");
  ASSERT_TRUE(wait_for_log(dir_ + "/server.out", "Server Addresses", 10s)) << slurp(dir_ + "/server.out");
  const std::string scenario = "deploy/scenarios/paper_ramp.pbtxt";
  ASSERT_EQ(wait_for(start_run({"--config", scenario, "--profile", profile}, dir_ + "/run.json"), 400s), 0)
      << slurp(dir_ + "/run.out");
  EXPECT_TRUE(alive(server)) << slurp(dir_ + "/server.out");
  // Asked to stop, it removes its shared-memory files itself (killed, it would leave them).
  kill(server, SIGINT);
  EXPECT_EQ(wait_for(server, 10s), 0) << slurp(dir_ + "/server.out");
  ASSERT_EQ(sim({"--config", scenario}, dir_ + "/sim.json"), 0);
  const Json run = Json::parse(slurp(dir_ + "/run.json"));
  EXPECT_TRUE(run["timing"]["complete"].get<bool>());
  const Json a = without_run_fields(run), b = without_run_fields(Json::parse(slurp(dir_ + "/sim.json")));
  EXPECT_EQ(a, b) << first_difference(a, b);
}

// --- realtime ---------------------------------------------------------------------------------

TEST_F(System, RealtimeFreeSwingingMeetsTheTargets) {
  // Sanitized, the targets are not checked (below), only that a realtime run with the fault
  // completes: 15 s of it, not the paper's 60.
  std::vector<std::string> args = {"--config", "deploy/scenarios/paper_free_swinging.pbtxt", "--mode", "realtime"};
  if (sanitized()) {
    args = with_sanitized_slack({"--mode", "realtime", "--duration", "15", "--fault",
                                 "joint=2,type=free_swinging,onset=3"});
  }
  Json r;
  for (int attempt = 1;; ++attempt) {
    const int status = wait_for(start_run(args, dir_ + "/run.json"), 300s);
    ASSERT_EQ(status, 0) << slurp(dir_ + "/run.out");
    r = Json::parse(slurp(dir_ + "/run.json"));
    // A stall of this VM longer than the services' loss timeout (50 ms; the machine alone stalls
    // that long now and then, more often under other load) makes a watcher lose a live service
    // and stop the arm, rightly; such a run tests nothing about the fault. It is run once more,
    // and the test says so; a second one fails below.
    const std::string lost = stall_stop(r);
    if (attempt > 1 || sanitized() || lost.empty()) break;
    std::printf("a stall of the machine stopped the run (\"%s\"): running the scenario again; the "
                "first run's files are in %s/attempt1\n", lost.c_str(), dir_.c_str());
    set_aside_first_attempt();
  }
  EXPECT_EQ(r["mode"], "realtime");
  ASSERT_TRUE(r["timing"]["deadline_misses"].is_number()) << r["timing"].dump();
  ASSERT_TRUE(r["timing"]["step_period_us"]["p99"].is_number());
  if (sanitized()) return note_sanitized("the paper's targets at 1 kHz");
  rfdi::test::expect_paper_targets(r, "free_swinging");
  std::printf("realtime: %s\n", r["timing"].dump().c_str());
}

// --- a service killed -------------------------------------------------------------------------

class KilledService : public System, public ::testing::WithParamInterface<const char*> {};

TEST_P(KilledService, CriticalAlertAndTheArmStopsWithin100ms) {
  const std::string victim = GetParam();
  pid_t run = -1;
  for (int attempt = 1;; ++attempt) {
    run = start_run({"--mode", "realtime", "--duration", "14", "--trace", dir_ + "/trace.csv"},
                    dir_ + "/run.json");
    ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 14000 steps", 45s)) << why_not_started();
    std::this_thread::sleep_for(3s);
    // The arm must be moving when the service dies. A stall of this VM longer than the plant's
    // miss limit (20 ms) or the services' loss timeout (50 ms; the machine alone stalls that
    // long now and then, README "Measured") brakes the arm first, by the plant's watchdog or by
    // the supervisor's safe stop, and such a run tests nothing: it is run once more, and the
    // test says so. A second one fails below.
    if (attempt > 1 || sanitized() ||
        slurp(dir_ + "/plant.log").find("brakes engaged") == std::string::npos) {
      break;
    }
    std::printf("the arm was braked before the kill (a stall of the machine; plant.log: %s): "
                "running the scenario again; the first run's files are in %s/attempt1\n",
                slurp(dir_ + "/plant.log").find("no torque command for") != std::string::npos
                    ? "the watchdog"
                    : "a command",
                dir_.c_str());
    kill(run, SIGTERM);
    ASSERT_GE(wait_for(run, 30s), 0);
    set_aside_first_attempt();
  }
  const auto pids = services();
  ASSERT_TRUE(pids.count(victim));
  const int64_t t_kill = mono_ns();
  ASSERT_EQ(kill(pids.at(victim), SIGKILL), 0);
  const int status = wait_for(run, 60s);
  const std::string out = slurp(dir_ + "/run.out");
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("rfdi-" + victim + " (pid " + std::to_string(pids.at(victim)) +
                     ") was killed by signal 9"),
            std::string::npos)
      << out;

  // The critical alert naming it: raised by the supervisor, or by the controller for the supervisor.
  ASSERT_TRUE(std::ifstream(dir_ + "/run.json").good()) << out;
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  EXPECT_FALSE(r["timing"]["complete"].get<bool>());
  if (sanitized()) return note_sanitized("the alert and the stop within 100 ms");
  const Json* alert = nullptr;
  for (const auto& a : r["alerts"]) {
    if (a["text"].get<std::string>().rfind(victim + " stopped answering", 0) == 0) alert = &a;
  }
  ASSERT_NE(alert, nullptr) << r["alerts"].dump(1);
  EXPECT_EQ((*alert)["severity"], "critical");
  const std::string raiser = victim == "supervisor" ? "controller" : "supervisor";
  const auto raiser_log = log_lines(dir_ + "/" + raiser + ".log");
  const Json* raised = find_line(raiser_log, victim + " stopped answering", t_kill);
  ASSERT_NE(raised, nullptr) << "no alert in the " << raiser << "'s log";
  std::printf("%s killed: alert by the %s %.1f ms later\n", victim.c_str(), raiser.c_str(),
              ((*raised)["mono_ns"].get<int64_t>() - t_kill) * 1e-6);
  if (victim == "plant") {  // the arm is the plant: nothing left to stop
    std::printf("SOAK victim=plant alert_ms=%.1f\n", ((*raised)["mono_ns"].get<int64_t>() - t_kill) * 1e-6);
    return;
  }

  // The arm at rest, every joint held, within 100 ms: the plant's log says when, its truth
  // (recorded by the recorder) that it stays held from then on.
  const auto plant = log_lines(dir_ + "/plant.log");
  EXPECT_EQ(find_line(plant, "arm at rest"), find_line(plant, "arm at rest", t_kill))
      << "the arm was stopped before the kill";
  const Json* rest = find_line(plant, "arm at rest", t_kill);
  ASSERT_NE(rest, nullptr) << "the plant never reported the arm at rest";
  const double stop_ms = ((*rest)["mono_ns"].get<int64_t>() - t_kill) * 1e-6;
  std::printf("%s killed: arm at rest %.1f ms later\n", victim.c_str(), stop_ms);
  EXPECT_LE(stop_ms, 100.0) << (*rest)["msg"];
  if (victim == "controller") {
    EXPECT_NE(find_line(plant, "no torque command for 20 consecutive steps", t_kill), nullptr)
        << "the plant did not brake by itself";
    // The watchdog's brake is an alert, critical, naming the plant and the missed commands.
    const Json* watchdog = nullptr;
    for (const auto& a : r["alerts"]) {
      if (a["text"].get<std::string>().rfind("plant: no torque command for 20 consecutive steps", 0) == 0) {
        watchdog = &a;
      }
    }
    ASSERT_NE(watchdog, nullptr) << r["alerts"].dump(1);
    EXPECT_EQ((*watchdog)["severity"], "critical");
  }
  const std::string msg = (*rest)["msg"];
  const int64_t rest_step = std::stoll(msg.substr(msg.rfind(' ') + 1));
  std::ifstream trace(dir_ + "/trace.csv");
  ASSERT_TRUE(trace.good());
  std::string header, line;
  std::getline(trace, header);
  std::vector<std::string> cols;
  std::stringstream hs(header);
  for (std::string c; std::getline(hs, c, ',');) cols.push_back(c);
  const auto col = [&](const std::string& name) {
    return static_cast<size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
  };
  const size_t t_col = col("t"), h1 = col("held1"), h2 = col("held2");
  ASSERT_LT(h2, cols.size());
  int64_t rows_after = 0, held_after = 0;
  while (std::getline(trace, line)) {
    std::vector<std::string> v;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) v.push_back(c);
    const auto k = std::llround(std::stod(v[t_col]) / 0.001);
    if (k < rest_step + 1) continue;
    ++rows_after;
    held_after += v[h1] == "1" && v[h2] == "1";
  }
  EXPECT_GT(rows_after, 0) << "the trace ends before the arm came to rest";
  EXPECT_EQ(held_after, rows_after) << "the truth shows a joint moving after the arm was at rest";
  // Whether the trace goes on to the plant's last step: measured (deploy/kill-soak.sh counts it),
  // not asserted. When the kill leaves Fast DDS's shared memory blocked for its watchdog's 1 s,
  // the recorder can lose steps for good (the report then says so: steps_lost, complete false).
  const auto stopped = find_line(plant, "stopped after ");
  ASSERT_NE(stopped, nullptr);
  const std::string sm = (*stopped)["msg"];
  const int64_t plant_steps = std::stoll(sm.substr(std::string("stopped after ").size()));
  const bool trace_complete = rows_after > 0 && held_after == rows_after &&
                              rest_step + 1 + rows_after >= plant_steps - 1;
  std::printf("SOAK victim=%s alert_ms=%.1f rest_ms=%.1f trace_complete=%d plant_steps=%lld\n",
              victim.c_str(), ((*raised)["mono_ns"].get<int64_t>() - t_kill) * 1e-6, stop_ms,
              trace_complete ? 1 : 0, static_cast<long long>(plant_steps));
}

INSTANTIATE_TEST_SUITE_P(EachService, KilledService,
                         ::testing::Values("plant", "controller", "detector", "identifier",
                                           "supervisor"));

// --- malformed input on the wire --------------------------------------------------------------

TEST_F(System, RoguePublisherChangesNothingAndIsCounted) {
  const std::string profile = "deploy/dds/local.xml";
  const std::string rogue = bin_dir() + "/tests/rfdi_rogue";
  helper({rogue, std::to_string(domain_), profile, "1000"}, dir_ + "/rogue.out");
  const std::vector<std::string> scenario = {"--fault", "joint=2,type=free_swinging,onset=2",
                                             "--duration", "5"};
  const int status = wait_for(start_run(scenario, dir_ + "/run.json"), 120s);
  ASSERT_EQ(status, 0) << slurp(dir_ + "/run.out");
  ASSERT_EQ(sim(scenario, dir_ + "/sim.json"), 0);
  const Json run = Json::parse(slurp(dir_ + "/run.json"));
  const Json a = without_run_fields(run), b = without_run_fields(Json::parse(slurp(dir_ + "/sim.json")));
  EXPECT_EQ(a, b) << first_difference(a, b);
  for (const char* s : {"controller", "detector", "identifier", "supervisor", "recorder"}) {
    EXPECT_GT(run["timing"]["inputs_dropped"][s].get<int>(), 0) << s << ": " << run["timing"].dump();
    const auto lines = log_lines(dir_ + "/" + std::string(s) + ".log");
    int reported = 0;
    for (const auto& l : lines) {
      reported += l["msg"].get<std::string>().rfind("dropped a sample on rfdi/plant/state", 0) == 0;
    }
    EXPECT_GE(reported, 1) << s;
    EXPECT_LE(reported, 2) << s << ": reported more than once";
  }
  kill(helpers_.back(), SIGTERM);
  EXPECT_EQ(wait_for(helpers_.back(), 10s), 0);
}

// --- operators ---------------------------------------------------------------------------------

TEST_F(System, AlertsShownToALateConsoleAndAcknowledged) {
  // The run must outlast three console commands started one after another; sanitized, each takes
  // seconds to start and match, so the run is given 30 s there.
  const std::string duration = sanitized() ? "30" : "15";
  const pid_t run = start_run(with_sanitized_slack({"--mode", "realtime", "--duration", duration, "--fault",
                                                    "joint=2,type=free_swinging,onset=1", "--set",
                                                    "supervisor.apply_responses=false"}),
                              dir_ + "/run.json");
  const int64_t t0 = mono_ns();
  const auto since = [t0] { return (mono_ns() - t0) * 1e-9; };
  ASSERT_TRUE(wait_for_log(dir_ + "/supervisor.log", "alert 2 ", 60s)) << slurp(dir_ + "/run.out");
  std::printf("CONSOLE alert 2 at %.1f s\n", since());
  const std::string d = std::to_string(domain_);
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "alerts", "--domain", d}, dir_ + "/alerts1.out"), 30s), 0)
      << slurp(dir_ + "/alerts1.out");
  const std::string before = slurp(dir_ + "/alerts1.out");
  EXPECT_NE(before.find("#1 "), std::string::npos) << before;
  EXPECT_NE(before.find("#2 "), std::string::npos) << before;
  EXPECT_NE(before.find("unacknowledged"), std::string::npos) << before;
  std::printf("CONSOLE alerts listed at %.1f s\n", since());
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "ack", "1", "--who", "tester", "--domain", d},
                           dir_ + "/ack.out"),
                     30s),
            0)
      << slurp(dir_ + "/ack.out");
  EXPECT_NE(slurp(dir_ + "/ack.out").find("alert 1 acknowledged by tester"), std::string::npos);
  std::printf("CONSOLE acknowledged at %.1f s (run of %s s)\n", since(), duration.c_str());
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "alerts", "--domain", d}, dir_ + "/alerts2.out"), 30s), 0)
      << slurp(dir_ + "/alerts2.out") << "\nrun:\n" << slurp(dir_ + "/run.out");
  const std::string after = slurp(dir_ + "/alerts2.out");
  const auto first = after.find("#1 ");
  ASSERT_NE(first, std::string::npos) << after;
  EXPECT_NE(after.substr(first, after.find('\n', first) - first).find("acknowledged by tester"),
            std::string::npos)
      << after;
  ASSERT_EQ(wait_for(run, 60s), 0) << slurp(dir_ + "/run.out");
  EXPECT_TRUE(wait_for_log(dir_ + "/supervisor.log", "alert 1 acknowledged by tester", 1s));
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  ASSERT_FALSE(r["alerts"].empty());
  EXPECT_EQ(r["alerts"][0]["id"], 1);
  EXPECT_TRUE(r["alerts"][0]["acknowledged"].get<bool>()) << r["alerts"][0].dump();
  for (size_t i = 1; i < r["alerts"].size(); ++i) {
    EXPECT_FALSE(r["alerts"][i]["acknowledged"].get<bool>()) << r["alerts"][i].dump();
  }
}

// --- seeing a running system: rfdi topics, echo, top -------------------------------------------

// The JSON lines of a command's output.
std::vector<Json> json_lines(const std::string& path) {
  std::vector<Json> out;
  std::istringstream in(slurp(path));
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '{') out.push_back(Json::parse(line));
  }
  return out;
}

TEST_F(System, ToolsSeeTopicsSamplesAndServices) {
  // The subject is what the tools see, not the pace: a service slowed by a loaded machine must not
  // be taken for a lost one (the slack of the sanitized runs, always).
  // 30 s: long enough that every tool below, started one after the other (each a participant
  // that discovers the system first, slower still under the sanitizers), sees it still running.
  const pid_t run = start_run({"--mode", "realtime", "--duration", "30", "--fault",
                               "joint=2,type=free_swinging,onset=1", "--set",
                               "supervisor.apply_responses=false", "--trace", dir_ + "/trace.csv",
                               "--set", "dds.service_timeout_ms=2000", "--set",
                               "plant.command_miss_limit=100000"},
                              dir_ + "/run.json");
  ASSERT_TRUE(wait_for_log(dir_ + "/supervisor.log", "alert 1 ", 60s)) << slurp(dir_ + "/run.out");
  const std::string d = std::to_string(domain_);

  // Every service, running, from its heartbeats (first: the run must still be running).
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "top", "--domain", d, "-n", "2", "--interval", "0.5"},
                            dir_ + "/top.out"),
                     30s),
            0)
      << slurp(dir_ + "/top.out");
  const std::string top = slurp(dir_ + "/top.out");
  const std::string last = top.substr(top.rfind("rfdi top"));
  for (const char* svc : {"plant", "controller", "detector", "identifier", "supervisor", "recorder"}) {
    const auto at = last.find(std::string("\n") + svc + " ");
    ASSERT_NE(at, std::string::npos) << svc << "\n" << top;
    const std::string row = last.substr(at + 1, last.find('\n', at + 1) - at - 1);
    EXPECT_NE(row.find("running"), std::string::npos) << row;
    EXPECT_NE(row.find(" yes "), std::string::npos) << row;
  }

  // Every topic with its type, its writers by service, and at least the readers rfdi makes.
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "topics", "--domain", d, "--json"}, dir_ + "/topics.out"), 30s), 0)
      << slurp(dir_ + "/topics.out");
  std::map<std::string, Json> topics;
  for (const Json& t : json_lines(dir_ + "/topics.out")) topics[t["topic"]] = t;
  const std::map<std::string, std::pair<std::string, std::vector<std::string>>> expected = {
      {"rfdi/plant/state", {"JointState", {"plant"}}},
      {"rfdi/plant/truth", {"PlantTruth", {"plant"}}},
      {"rfdi/plant/injected", {"InjectionResult", {"plant"}}},
      {"rfdi/plant/inject", {"FaultInjection", {}}},
      {"rfdi/control/torque", {"TorqueCommand", {"controller"}}},
      {"rfdi/detector/residual", {"Residual", {"detector"}}},
      {"rfdi/detector/detection", {"FaultDetection", {"detector"}}},
      {"rfdi/identifier/signature", {"FaultSignature", {"identifier"}}},
      {"rfdi/supervisor/diagnosis", {"FaultDiagnosis", {"supervisor"}}},
      {"rfdi/supervisor/accommodation", {"AccommodationCommand", {"supervisor"}}},
      {"rfdi/supervisor/status", {"SupervisorStatus", {"supervisor"}}},
      {"rfdi/supervisor/alert", {"Alert", {"controller", "plant", "supervisor"}}},
      {"rfdi/operator/ack", {"AlertAck", {}}},
      {"rfdi/health", {"Heartbeat", {"controller", "detector", "identifier", "plant", "recorder", "supervisor"}}},
  };
  for (const auto& [name, want] : expected) {
    ASSERT_TRUE(topics.count(name)) << name << "\n" << slurp(dir_ + "/topics.out");
    EXPECT_EQ(topics[name]["types"], Json::array({"rfdi::msg::" + want.first})) << name;
    EXPECT_EQ(topics[name]["writers"].get<std::vector<std::string>>(), want.second) << name;
  }
  EXPECT_EQ(topics["rfdi/plant/state"]["readers"],
            Json::array({"controller", "detector", "identifier", "recorder", "supervisor"}));
  // The QoS as discovered: the state writer's profile (no deadline offered, deploy/dds/local.xml).
  EXPECT_EQ(topics["rfdi/plant/state"]["writer_qos"].get<std::string>(), "reliable volatile");

  // Samples of the state stream, checked below against the recorder's trace of the same steps.
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "echo", "rfdi/plant/state", "--domain", d, "--json", "-n", "50"},
                            dir_ + "/echo.out"),
                     30s),
            0)
      << slurp(dir_ + "/echo.out");
  const std::vector<Json> states = json_lines(dir_ + "/echo.out");
  ASSERT_EQ(states.size(), 50u);

  // The alerts, to a late joiner: the first one as the report has it.
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "echo", "rfdi/supervisor/alert", "--domain", d, "--json", "-n", "1"},
                            dir_ + "/alert.out"),
                     30s),
            0)
      << slurp(dir_ + "/alert.out");
  const std::vector<Json> alerts = json_lines(dir_ + "/alert.out");
  ASSERT_EQ(alerts.size(), 1u);

  ASSERT_EQ(wait_for(run, 60s), 0) << slurp(dir_ + "/run.out");
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  bool found = false;
  for (const Json& a : r["alerts"]) {
    if (a.value("id", Json()) == alerts[0].value("id", Json())) {
      found = true;
      EXPECT_EQ(a.value("text", Json()), alerts[0].value("text", Json()));
      EXPECT_NEAR(a.value("t_s", -1.0), alerts[0].value("t", -2.0), 1e-9);
    }
  }
  EXPECT_TRUE(found) << alerts[0].dump();

  // The trace's q at each echoed step (printed to 9 significant digits).
  std::map<long long, std::vector<double>> trace;
  std::istringstream in(slurp(dir_ + "/trace.csv"));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(row, cell, ',') && v.size() < 3) v.push_back(std::stod(cell));
    trace[std::llround(v[0] * 1000)] = {v[1], v[2]};
  }
  for (const Json& s : states) {
    const long long k = s["k"];
    ASSERT_TRUE(trace.count(k)) << k;
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(s["q"][i].get<double>(), trace[k][i], 1e-8 * std::max(1.0, std::abs(trace[k][i]))) << k;
    }
  }
}

TEST_F(System, ToolsSayWhereTheyLookedWhenNothingAnswers) {
  const std::string d = std::to_string(domain_);
  for (const std::vector<std::string>& cmd :
       {std::vector<std::string>{"topics"}, {"echo", "rfdi/plant/state"}, {"top"}}) {
    std::vector<std::string> a = {rfdi_bin()};
    a.insert(a.end(), cmd.begin(), cmd.end());
    a.insert(a.end(), {"--domain", d, "--wait", "1"});
    EXPECT_EQ(wait_for(helper(a, dir_ + "/none.out"), 30s), 1) << cmd[0];
    const std::string out = slurp(dir_ + "/none.out");
    EXPECT_NE(out.find("on domain " + d + " (profile: the built-in default profile"), std::string::npos)
        << out;
  }
  EXPECT_EQ(wait_for(helper({rfdi_bin(), "echo", "rfdi/no/such", "--domain", d}, dir_ + "/bad.out"), 30s), 2);
  EXPECT_NE(slurp(dir_ + "/bad.out").find("unknown topic 'rfdi/no/such'"), std::string::npos);
}

// --- faults injected into a running system ------------------------------------------------------

TEST_F(System, InjectedFaultIsDetectedClassifiedAndScored) {
  const std::string d = std::to_string(domain_);
  int64_t onset_step = 0;
  Json r;
  for (int attempt = 1;; ++attempt) {
    const pid_t run = start_run({"--mode", "realtime", "--duration", "8", "--config",
                                 "deploy/scenarios/fault_free.pbtxt"},
                                dir_ + "/run.json");
    ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 8000 steps", 45s)) << why_not_started();
    std::this_thread::sleep_for(2s);
    // Refused before anything is sent: the arm has two joints.
    EXPECT_EQ(wait_for(helper({rfdi_bin(), "inject", "--fault", "joint=3,type=free_swinging", "--domain", d},
                              dir_ + "/inject_bad.out"),
                       30s),
              2);
    EXPECT_NE(slurp(dir_ + "/inject_bad.out").find("joint"), std::string::npos) << slurp(dir_ + "/inject_bad.out");
    ASSERT_EQ(wait_for(helper({rfdi_bin(), "inject", "--fault", "joint=2,type=free_swinging", "--domain", d,
                               "--who", "tester"},
                              dir_ + "/inject.out"),
                       30s),
              0)
        << slurp(dir_ + "/inject.out");
    const std::string answer = slurp(dir_ + "/inject.out");
    const auto at = answer.find("fault injected: joint 2 free_swinging from step ");
    ASSERT_NE(at, std::string::npos) << answer;
    onset_step = std::stoll(answer.substr(at + 48));
    EXPECT_GT(onset_step, 2000);
    EXPECT_LT(onset_step, 8000);
    ASSERT_EQ(wait_for(run, 60s), 0) << slurp(dir_ + "/run.out");
    EXPECT_TRUE(wait_for_log(dir_ + "/plant.log", "fault injected by tester: joint 2", 1s));
    r = Json::parse(slurp(dir_ + "/run.json"));
    // A stall of the machine past the 50 ms loss timeout stops the arm before the class is known
    // (seen once in a full suite: the supervisor silent for 57 ms, 3 s after the injection): run
    // once more, as RealtimeFreeSwingingMeetsTheTargets does.
    const std::string lost = stall_stop(r);
    if (attempt > 1 || sanitized() || lost.empty()) break;
    std::printf("a stall of the machine stopped the run (\"%s\"): running it again; the first run's "
                "files are in %s/attempt1\n", lost.c_str(), dir_.c_str());
    set_aside_first_attempt();
  }

  // The recorder scored it as a configured fault: listed, detected (no false alarm), classified.
  ASSERT_EQ(r["faults"].size(), 1u) << r["faults"].dump();
  EXPECT_EQ(r["faults"][0]["joint"], 2);
  EXPECT_EQ(r["faults"][0]["type"], "free_swinging");
  EXPECT_NEAR(r["faults"][0]["onset_s"].get<double>(), onset_step * 0.001, 1e-9);
  if (sanitized()) return note_sanitized("the detection at 1 kHz");
  EXPECT_TRUE(r["false_alarms"].empty()) << r["false_alarms"].dump();
  ASSERT_EQ(r["detections"].size(), 1u) << r["detections"].dump();
  EXPECT_EQ(r["detections"][0]["joint"], 2);
  EXPECT_GT(r["detections"][0]["delay_ms"].get<double>(), 0.0);
  EXPECT_LT(r["detections"][0]["delay_ms"].get<double>(), 200.0);
  bool classified = false;
  for (const auto& a : r["alerts"]) {
    classified |= a["text"].get<std::string>().rfind("joint 2: free_swinging", 0) == 0;
  }
  EXPECT_TRUE(classified) << r["alerts"].dump(1);
}

// An injection with an onset still ahead is exactly a configured fault: the lockstep report
// equals rfdi sim's with that fault on the command line.
TEST_F(System, InjectedFaultInLockstepEqualsTheConfiguredOne) {
  const std::vector<std::string> base = {"--config", "deploy/scenarios/fault_free.pbtxt", "--duration", "12"};
  const std::string fault = "joint=1,type=ramp,onset=9,slope=0.3";
  const pid_t run = start_run(base, dir_ + "/run.json");
  // Sent at once: it usually reaches the plant while it still waits for the other services, the
  // path a busy start-up takes; one that comes later is applied from its onset all the same.
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "inject", "--fault", fault, "--domain", std::to_string(domain_),
                             "--wait", "30"},
                            dir_ + "/inject.out"),
                     30s),
            0)
      << slurp(dir_ + "/inject.out");
  EXPECT_NE(slurp(dir_ + "/inject.out").find("fault injected: joint 1 ramp from step 9000 "),
            std::string::npos)
      << slurp(dir_ + "/inject.out") << " (the plant had passed step 9000 before the injection came?)";
  ASSERT_EQ(wait_for(run, 300s), 0) << slurp(dir_ + "/run.out");
  std::vector<std::string> with_fault = base;
  with_fault.insert(with_fault.end(), {"--fault", fault});
  ASSERT_EQ(sim(with_fault, dir_ + "/sim.json"), 0);
  const Json a = without_run_fields(Json::parse(slurp(dir_ + "/run.json")));
  const Json b = without_run_fields(Json::parse(slurp(dir_ + "/sim.json")));
  EXPECT_EQ(a, b) << first_difference(a, b);
  EXPECT_FALSE(b["detections"].empty()) << "the ramp was never detected: the comparison shows little";
}

// --- crafted samples on the wire ----------------------------------------------------------------

// A rogue writer joins a running lockstep system and publishes, over and over, every crafted
// sample a hostile tester found (rogue.cc): each is rejected and counted, every service survives,
// and the run equals rfdi sim's: the fault is still detected, classified and answered.
TEST_F(System, CraftedSamplesAreRejectedCountedAndChangeNothing) {
  const std::vector<std::string> scenario = {"--fault", "joint=1,type=free_swinging,onset=18",
                                             "--duration", "24", "--set", "supervisor.apply_responses=true"};
  const pid_t run = start_run(scenario, dir_ + "/run.json");
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 24000 steps", 45s)) << why_not_started();
  const std::string rogue = bin_dir() + "/tests/rfdi_rogue";
  helper({rogue, std::to_string(domain_), "deploy/dds/local.xml", "400", "crafted"}, dir_ + "/rogue.out");
  ASSERT_EQ(wait_for(run, 300s), 0) << slurp(dir_ + "/run.out");
  ASSERT_EQ(sim(scenario, dir_ + "/sim.json"), 0);
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  const Json a = without_run_fields(r), b = without_run_fields(Json::parse(slurp(dir_ + "/sim.json")));
  EXPECT_EQ(a, b) << first_difference(a, b);
  ASSERT_FALSE(b["detections"].empty());
  EXPECT_FALSE(b["responses"].empty());
  // Every service read some of it and dropped it.
  for (const char* svc : {"plant", "controller", "detector", "identifier", "supervisor", "recorder"}) {
    EXPECT_GT(r["timing"]["inputs_dropped"][svc].get<int>(), 0) << svc << ": " << r["timing"].dump();
  }
  const std::string recorder = slurp(dir_ + "/recorder.log");
  EXPECT_NE(recorder.find("dropped a sample on rfdi/supervisor/diagnosis"), std::string::npos);
  EXPECT_NE(slurp(dir_ + "/controller.log").find("dropped a sample on rfdi/supervisor/accommodation"),
            std::string::npos);
  // The forged heartbeats (a pid that does not exist) did not make anyone lost.
  EXPECT_NE(slurp(dir_ + "/supervisor.log").find(" from pid 999999 on "), std::string::npos);
  for (const auto& a : r["alerts"]) {
    EXPECT_EQ(a["text"].get<std::string>().find("stopped answering"), std::string::npos) << a.dump();
  }
  kill(helpers_.back(), SIGTERM);
  EXPECT_EQ(wait_for(helpers_.back(), 10s), 0);
}

// --- a stalled service ----------------------------------------------------------------------------

// The detector stopped (SIGSTOP) for 2 s and resumed: its loss is raised and the arm stopped (in
// advisory mode too), it is announced again once it answers, the identifier and the supervisor
// go on past the gap, and the report says the run is not complete and what is missing.
TEST_F(System, AStalledDetectorIsLostThenRecoveredAndTheReportSaysWhatIsMissing) {
  const pid_t run = start_run({"--mode", "realtime", "--duration", "9", "--set",
                               "supervisor.apply_responses=false", "--config",
                               "deploy/scenarios/fault_free.pbtxt"},
                              dir_ + "/run.json");
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 9000 steps", 45s)) << why_not_started();
  std::this_thread::sleep_for(2s);
  const pid_t detector = services().at("detector");
  ASSERT_EQ(kill(detector, SIGSTOP), 0);
  std::this_thread::sleep_for(2s);
  ASSERT_EQ(kill(detector, SIGCONT), 0);
  ASSERT_EQ(wait_for(run, 60s), 0) << slurp(dir_ + "/run.out");
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  EXPECT_FALSE(r["timing"]["complete"].get<bool>()) << r["timing"].dump();
  if (sanitized()) return note_sanitized("the loss and recovery at 1 kHz");
  bool lost = false, back = false;
  for (const auto& a : r["alerts"]) {
    const std::string text = a["text"];
    lost |= text.rfind("detector stopped answering", 0) == 0 && a["severity"] == "critical" &&
            a["response"] == "safe_stop";
    back |= text.rfind("detector answering again", 0) == 0 && a["severity"] == "info";
  }
  EXPECT_TRUE(lost) << r["alerts"].dump(1);
  EXPECT_TRUE(back) << r["alerts"].dump(1);
  EXPECT_FALSE(r["timing"]["complete"].get<bool>()) << r["timing"].dump();
  EXPECT_GT(r["timing"]["steps_filled_in"].get<int64_t>() + r["timing"]["steps_lost"].get<int64_t>(), 0)
      << r["timing"].dump();
  EXPECT_TRUE(r["false_alarms"].empty()) << r["false_alarms"].dump();
  // Downstream went on past the gap, to the end.
  for (const char* svc : {"identifier", "supervisor"}) {
    EXPECT_TRUE(wait_for_log(dir_ + "/" + svc + ".log", "skipped to step", 1s)) << svc;
  }
  const auto plant = log_lines(dir_ + "/plant.log");
  EXPECT_NE(find_line(plant, "arm at rest"), nullptr) << "the safe stop never held the arm";
}

// The plant stopped (SIGSTOP) for good mid-run: alive, but silent. The recorder does not wait for
// it forever: after 5 s of silence it takes the plant for gone and writes what it has (not
// complete), and rfdi run then ends the run, killing the plant that would not stop.
TEST_F(System, APlantAliveButSilentEndsTheRecordingAfterFiveSeconds) {
  const pid_t run = start_run({"--mode", "realtime", "--duration", "40", "--config",
                               "deploy/scenarios/fault_free.pbtxt"},
                              dir_ + "/run.json");
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 40000 steps", 45s)) << why_not_started();
  std::this_thread::sleep_for(1s);
  const pid_t plant = services().at("plant");
  const int64_t t_stop = mono_ns();
  ASSERT_EQ(kill(plant, SIGSTOP), 0);
  const auto given_up = wait_for_log_line(dir_ + "/recorder.log", "has been silent for", t_stop, 30s);
  kill(plant, SIGCONT);  // not needed to end it (SIGKILL is), but leaves nothing stopped on failure
  ASSERT_TRUE(given_up) << slurp(dir_ + "/recorder.log");
  const double after_s = ((*given_up)["mono_ns"].get<int64_t>() - t_stop) * 1e-9;
  std::printf("the recorder gave up on the silent plant %.1f s after it was stopped\n", after_s);
  // The recorder counts the silence from the plant's last heartbeat it received, which came up to
  // a heartbeat period (10 ms) and its delivery before the stop: the service timeout (50 ms)
  // bounds how old it was.
  EXPECT_GE(after_s, 5.0 - 0.05);
  ASSERT_EQ(wait_for(run, 30s), 0) << slurp(dir_ + "/run.out");
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  EXPECT_FALSE(r["timing"]["complete"].get<bool>()) << r["timing"].dump();
  // What came before the stop is scored: about a second of steps, of the 40,000.
  const int64_t scored = r["steps"].get<int64_t>();
  EXPECT_GT(scored, 200) << r["timing"].dump();
  EXPECT_LT(scored, 40000) << r["timing"].dump();
}

// --- a service restarted by hand ------------------------------------------------------------------

// The six services started one by one (as their systemd units do); the detector killed and
// started again rejoins the running realtime system within 1 s: the supervisor raises the loss
// and clears it with an info alert.
TEST_F(System, ARestartedDetectorRejoinsWithinOneSecond) {
  const std::vector<std::string> common = with_sanitized_slack(
      {"--config", "deploy/scenarios/fault_free.pbtxt", "--mode", "realtime", "--duration", "14",
       "--domain", std::to_string(domain_), "--profile", "deploy/dds/local.xml"});
  std::map<std::string, pid_t> pids;
  std::ofstream list(dir_ + "/services.txt");
  const auto start_service = [&](const std::string& name, const std::string& log) {
    std::vector<std::string> argv = {bin_dir() + "/rfdi-" + name, "--log-json", dir_ + "/" + log};
    argv.insert(argv.end(), common.begin(), common.end());
    if (name == "recorder") argv.insert(argv.end(), {"--report", dir_ + "/run.json"});
    const pid_t pid = helper(argv, dir_ + "/" + log + ".out");
    list << name << " " << pid << "\n";
    list.flush();
    return pid;
  };
  for (const char* name : {"plant", "controller", "detector", "identifier", "supervisor", "recorder"}) {
    pids[name] = start_service(name, std::string(name) + ".log");
  }
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 14000 steps", 45s)) << why_not_started();
  std::this_thread::sleep_for(3s);
  // A stall of a loaded machine may make the supervisor take a service for lost (and back) on its
  // own: only the lines and alerts of this kill and this restart count.
  const pid_t killed = pids["detector"];
  const int64_t t_kill = mono_ns();
  ASSERT_EQ(kill(killed, SIGKILL), 0);
  waitpid(killed, nullptr, 0);
  ASSERT_TRUE(wait_for_log_line(dir_ + "/supervisor.log", "detector stopped answering", t_kill, 5s));
  const int64_t t_restart = mono_ns();
  pids["detector2"] = start_service("detector", "detector2.log");
  const auto again = wait_for_log_line(dir_ + "/supervisor.log", "detector answering again", t_restart, 10s);
  ASSERT_TRUE(again) << slurp(dir_ + "/supervisor.log");
  const double rejoin_ms = ((*again)["mono_ns"].get<int64_t>() - t_restart) * 1e-6;
  std::printf("detector restarted: answering again %.0f ms after it was started\n", rejoin_ms);
  // The target is 1 s. Measured here: 156-574 ms, idle or with two busy loops beside it; before
  // each participant took ports no dead one had left (common/dds/node.cc), 0.76-2.2 s.
  if (sanitized()) {
    note_sanitized("the rejoin's time");
  } else {
    EXPECT_LT(rejoin_ms, 1000.0);
  }
  // The run goes on to its end and the recorder reports both alerts.
  EXPECT_EQ(wait_for(pids["recorder"], 60s), 0);
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  const std::string gone = "detector stopped answering (its process " + std::to_string(killed) + " is gone)";
  const std::string back_again = "detector answering again (pid " + std::to_string(pids["detector2"]) + ")";
  int lost = 0, back = 0;
  for (const auto& a : r["alerts"]) {
    lost += a["text"].get<std::string>().rfind(gone, 0) == 0;
    back += a["text"].get<std::string>().rfind(back_again, 0) == 0;
  }
  EXPECT_EQ(lost, 1) << gone << "\n" << r["alerts"].dump(1);
  // (Once, or again after a stall of the loaded machine took the new detector for lost.)
  EXPECT_GE(back, 1) << back_again << "\n" << r["alerts"].dump(1);
  for (const auto& [name, pid] : pids) {
    if (name != "recorder" && name != "detector") kill(pid, SIGTERM);
  }
  for (const auto& [name, pid] : pids) {
    if (name != "recorder" && name != "detector") {
      EXPECT_GE(wait_for(pid, 10s), 0) << name;
    }
  }
}

// --- one run per domain, nothing left by a killed run ---------------------------------------------

TEST_F(System, ASecondRunOnTheDomainIsRefusedAndAKilledRunLeavesNoSharedMemory) {
  const pid_t run = start_run({"--mode", "realtime", "--duration", "30"}, dir_ + "/run.json");
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 30000 steps", 60s)) << slurp(dir_ + "/run.out");
  const std::vector<std::string> second = {rfdi_bin(), "run", "--domain", std::to_string(domain_),
                                           "--run-dir", dir_ + "/second", "--report", dir_ + "/second.json"};
  EXPECT_EQ(wait_for(start(second, dir_ + "/second.out"), 30s), 2);
  EXPECT_NE(slurp(dir_ + "/second.out").find("is in use by another rfdi run (pid " + std::to_string(run)),
            std::string::npos)
      << slurp(dir_ + "/second.out");
  EXPECT_FALSE(std::ifstream(dir_ + "/second.json").good());
  // Killed outright: its services die with it, and its janitor removes what they left in
  // /dev/shm, holding the domain's lock until it is done.
  const auto services_before = services();
  ASSERT_EQ(kill(run, SIGKILL), 0);
  waitpid(run, nullptr, 0);
  runs_.clear();
  const std::string lock = "/tmp/rfdi-domain-" + std::to_string(domain_) + ".lock";
  const int fd = open(lock.c_str(), O_RDONLY);
  ASSERT_GE(fd, 0);
  bool locked = false;
  for (auto until = std::chrono::steady_clock::now() + 20s; std::chrono::steady_clock::now() < until;) {
    if (flock(fd, LOCK_EX | LOCK_NB) == 0) {
      locked = true;
      break;
    }
    std::this_thread::sleep_for(20ms);
  }
  close(fd);
  ASSERT_TRUE(locked) << "the janitor still holds the lock after 20 s";
  for (const auto& [name, pid] : services_before) EXPECT_FALSE(alive(pid)) << name;
  std::string left;
  for (const auto& n : rfdi::fastdds_shm_files()) {
    if (shm_before_.count(n) == 0) left += " " + n;
  }
  EXPECT_TRUE(left.empty()) << "left by the killed run:" << left;
}

// --- bad configuration ------------------------------------------------------------------------

TEST_F(System, BadConfigurationIsRejectedBeforeAnythingStarts) {
  EXPECT_EQ(wait_for(start({bin_dir() + "/rfdi-detector", "--set", "run.mode=bogus"},
                           dir_ + "/det.out"),
                     30s),
            2);
  EXPECT_NE(slurp(dir_ + "/det.out").find("run.mode"), std::string::npos) << slurp(dir_ + "/det.out");
  EXPECT_EQ(wait_for(start_run({"--set", "detector.beta=-1"}, dir_ + "/run.json"),
                     30s),
            2);
  EXPECT_NE(slurp(dir_ + "/run.out").find("detector.beta"), std::string::npos) << slurp(dir_ + "/run.out");
  EXPECT_TRUE(services().empty()) << "services were started";
  EXPECT_FALSE(std::ifstream(dir_ + "/run.json").good());
}

}  // namespace
