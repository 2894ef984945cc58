// DDS Security, on the distributed system for real: `rfdi run --secure` with credentials that
// deploy/security/make-credentials.sh makes into each test's own directory. A secured run gives
// rfdi sim's report; a participant without credentials, or with permissions it signed itself,
// discovers nothing and changes nothing; an identity without write rights is refused its writers,
// and nothing it tries reaches a service; the operator's credentials inject and acknowledge;
// missing credentials are refused before anything starts. Each test on its own domain, its
// children and shared-memory files cleaned up (the System fixture), one at a time (RUN_SERIAL).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "tests/system/harness.h"
// cpp-httplib last: its macros clash with names in other headers.
#include <httplib.h>

namespace {

using namespace rfdi::systest;
namespace fs = std::filesystem;

class Secured : public System {
 protected:
  void SetUp() override {
    System::SetUp();
    // Domains of its own (40-59), apart from system_test's (100-219).
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    domain_ = 40 + static_cast<int>(std::hash<std::string>{}(name) % 20);
    creds_ = dir_ + "/credentials";
    ASSERT_EQ(make_credentials(creds_), 0) << slurp(dir_ + "/credentials.out");
  }

  // deploy/security/make-credentials.sh into `out`, with another rights table if given.
  int make_credentials(const std::string& out, const std::string& rights = "") {
    std::vector<std::string> a = {"/bin/bash", "deploy/security/make-credentials.sh", "--days", "2"};
    if (!rights.empty()) a.insert(a.end(), {"--rights", rights});
    a.push_back(out);
    return wait_for(start(a, dir_ + "/credentials.out"), 60s);
  }

  std::vector<std::string> secure(std::vector<std::string> args) const {
    args.insert(args.end(), {"--secure", creds_});
    return args;
  }
  std::string d() const { return std::to_string(domain_); }
  std::string intruder() const { return bin_dir() + "/tests/rfdi_intruder"; }

  // Stops an intruder (SIGTERM) and returns what it printed as JSON.
  Json stop_intruder(pid_t pid, const std::string& out) {
    kill(pid, SIGTERM);
    EXPECT_EQ(wait_for(pid, 20s), 0) << slurp(out);
    const std::string text = slurp(out);
    const auto at = text.rfind("{\"readers\"");  // its last line, one JSON object
    if (at == std::string::npos) {
      ADD_FAILURE() << "no summary from the intruder: " << text;
      return Json::object();
    }
    return Json::parse(text.substr(at, text.find('\n', at) - at));
  }

  // Nothing from outside reached any service: not even a sample to drop.
  static void expect_nothing_dropped(const Json& run) {
    for (const char* s : {"plant", "controller", "detector", "identifier", "supervisor", "recorder"}) {
      EXPECT_EQ(run["timing"]["inputs_dropped"][s].get<int>(), 0) << s << ": " << run["timing"].dump();
    }
  }

  // The scenario of the intruder tests: a fault the system detects, classifies and answers (the
  // arm is braked and stopped), so forged commands and acknowledgements would have something to
  // change.
  const std::vector<std::string> scenario_ = {"--fault", "joint=2,type=free_swinging,onset=2",
                                              "--duration", "8", "--set", "supervisor.apply_responses=true"};
  std::string creds_;
};

// --- a secured run is the same run -------------------------------------------------------------

class SecuredLockstep : public Secured, public ::testing::WithParamInterface<const char*> {};

TEST_P(SecuredLockstep, SameReportAsTheInProcessSimulation) {
  const std::string scenario = std::string("deploy/scenarios/") + GetParam() + ".pbtxt";
  const int status = wait_for(start_run(secure({"--config", scenario}), dir_ + "/run.json"), 400s);
  ASSERT_EQ(status, 0) << slurp(dir_ + "/run.out");
  ASSERT_EQ(sim({"--config", scenario}, dir_ + "/sim.json"), 0);
  // The services read the credentials from the configuration rfdi run wrote (absolute).
  EXPECT_NE(slurp(dir_ + "/config.pbtxt").find("security_dir: \"" + fs::canonical(creds_).string() + "\""),
            std::string::npos);
  const Json run = Json::parse(slurp(dir_ + "/run.json"));
  EXPECT_EQ(run["mode"], "lockstep");
  EXPECT_TRUE(run["timing"]["complete"].get<bool>()) << run["timing"].dump();
  EXPECT_FALSE(run["detections"].empty());
  const Json a = without_run_fields(run), b = without_run_fields(Json::parse(slurp(dir_ + "/sim.json")));
  EXPECT_EQ(a, b) << first_difference(a, b);
  std::printf("secured lockstep %s: %s\n", GetParam(), run["timing"].dump().c_str());
}

INSTANTIATE_TEST_SUITE_P(Paper, SecuredLockstep,
                         ::testing::Values("paper_free_swinging", "paper_ramp", "paper_saturated"));

// --- strangers -----------------------------------------------------------------------------------

// A participant with no credentials at all, and one with a genuine identity but permissions it
// signed itself (granting it every topic), join the domain of a secured lockstep run before it
// starts and write forged injections, commands, acknowledgements, states and torques throughout;
// rfdi's own console without --secure tries an injection and a listing. Neither is authenticated:
// they match nothing, read nothing, no service even sees a sample to drop, and the report equals
// rfdi sim's.
TEST_F(Secured, StrangersDiscoverNothingAndChangeNothing) {
  // The forger: the observer's genuine certificate and key, with a CA of its own that signs a
  // governance and permissions to publish everything.
  const std::string forger_ca = dir_ + "/forger-ca", forged = dir_ + "/forged";
  {
    std::ofstream rights(dir_ + "/forged-rights.txt");
    rights << "observer publish rfdi/*\nobserver subscribe rfdi/*\n";
  }
  ASSERT_EQ(make_credentials(forger_ca, dir_ + "/forged-rights.txt"), 0) << slurp(dir_ + "/credentials.out");
  fs::create_directories(forged + "/observer");
  const auto copy = [](const std::string& from, const std::string& to) {
    fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  };
  copy(creds_ + "/identity_ca.pem", forged + "/identity_ca.pem");
  copy(creds_ + "/observer/cert.pem", forged + "/observer/cert.pem");
  copy(creds_ + "/observer/key.pem", forged + "/observer/key.pem");
  copy(forger_ca + "/permissions_ca.pem", forged + "/permissions_ca.pem");
  copy(forger_ca + "/governance.p7s", forged + "/governance.p7s");
  copy(forger_ca + "/observer/permissions.p7s", forged + "/observer/permissions.p7s");

  // Both find the services as any participant would (secure.xml's discovery: loopback unicast).
  const pid_t stranger = helper({intruder(), d(), "deploy/dds/secure.xml", "200"}, dir_ + "/stranger.out");
  const pid_t forger = helper({intruder(), d(), "", "200", forged, "observer"}, dir_ + "/forger.out");
  const pid_t run = start_run(secure(scenario_), dir_ + "/run.json");
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 8000 steps", 60s)) << slurp(dir_ + "/run.out");
  // The console without credentials finds no one.
  EXPECT_EQ(wait_for(helper({rfdi_bin(), "inject", "--fault", "joint=1,type=locked", "--domain", d(), "--wait", "2",
                             "--profile", "deploy/dds/secure.xml"},
                            dir_ + "/inject.out"),
                     30s),
            1);
  EXPECT_NE(slurp(dir_ + "/inject.out").find("no plant"), std::string::npos) << slurp(dir_ + "/inject.out");
  EXPECT_EQ(wait_for(helper({rfdi_bin(), "alerts", "--domain", d(), "--wait", "2", "--profile", "deploy/dds/secure.xml"},
                            dir_ + "/alerts.out"),
                     30s),
            1);
  ASSERT_EQ(wait_for(run, 300s), 0) << slurp(dir_ + "/run.out");

  for (const auto& [who, pid] : {std::pair<std::string, pid_t>{"stranger", stranger}, {"forger", forger}}) {
    const Json j = stop_intruder(pid, dir_ + "/" + who + ".out");
    ASSERT_TRUE(j.contains("writers")) << who;
    for (const auto& [topic, w] : j["writers"].items()) {
      EXPECT_EQ(w["refused"], "") << who << " " << topic << ": its own side lets it write";
      EXPECT_GT(w["written"].get<int>(), 0) << who << " " << topic;
      EXPECT_EQ(w["max_matched"], 0) << who << " " << topic << ": matched a reader";
    }
    for (const auto& [topic, r] : j["readers"].items()) {
      EXPECT_EQ(r["max_matched"], 0) << who << " " << topic << ": matched a writer";
      EXPECT_EQ(r["samples"], 0) << who << " " << topic << ": read something";
    }
  }
  ASSERT_EQ(sim(scenario_, dir_ + "/sim.json"), 0);
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  const Json a = without_run_fields(r), b = without_run_fields(Json::parse(slurp(dir_ + "/sim.json")));
  EXPECT_EQ(a, b) << first_difference(a, b);
  ASSERT_FALSE(b["responses"].empty()) << "nothing was answered: the comparison shows little";
  expect_nothing_dropped(r);
  EXPECT_EQ(slurp(dir_ + "/plant.log").find("fault injected by"), std::string::npos);
}

// --- an identity without the rights ----------------------------------------------------------

// The observer (a genuine identity whose permissions grant reading only) and the detector's
// identity try what only the operator may: their writers are refused by their own participant
// (Fast DDS's access control), the console says so (exit 1), and nothing reaches a service. The
// observer reads the state stream: it is authenticated; writing is what it may not do.
TEST_F(Secured, AnIdentityWithoutWriteRightsIsRefused) {
  const pid_t observer = helper({intruder(), d(), "", "200", creds_, "observer"}, dir_ + "/observer.out");
  const pid_t run = start_run(secure(scenario_), dir_ + "/run.json");
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 8000 steps", 60s)) << slurp(dir_ + "/run.out");
  struct Try {
    std::vector<std::string> cmd;
    std::string out, refusal;
  };
  const std::vector<Try> tries = {
      {{"inject", "--fault", "joint=1,type=locked", "--identity", "observer"}, "inject_observer.out",
       "not permitted: write rfdi/plant/inject (identity 'observer'"},
      {{"inject", "--fault", "joint=1,type=locked", "--identity", "detector"}, "inject_detector.out",
       "not permitted: write rfdi/plant/inject, read rfdi/plant/injected (identity 'detector'"},
      {{"ack", "1", "--identity", "observer"}, "ack_observer.out",
       "not permitted: write rfdi/operator/ack (identity 'observer'"},
  };
  for (const auto& t : tries) {
    std::vector<std::string> a = {rfdi_bin()};
    a.insert(a.end(), t.cmd.begin(), t.cmd.end());
    a.insert(a.end(), {"--domain", d(), "--wait", "2", "--secure", creds_});
    EXPECT_EQ(wait_for(helper(a, dir_ + "/" + t.out), 30s), 1) << t.out;
    EXPECT_NE(slurp(dir_ + "/" + t.out).find(t.refusal), std::string::npos) << slurp(dir_ + "/" + t.out);
  }
  ASSERT_EQ(wait_for(run, 300s), 0) << slurp(dir_ + "/run.out");

  const Json j = stop_intruder(observer, dir_ + "/observer.out");
  ASSERT_TRUE(j.contains("writers"));
  for (const auto& [topic, w] : j["writers"].items()) {
    EXPECT_NE(w["refused"].get<std::string>().find("not permitted: write " + topic), std::string::npos)
        << topic << ": " << w.dump();
    EXPECT_EQ(w["written"], 0) << topic;
  }
  EXPECT_GE(j["readers"]["rfdi/plant/state"]["max_matched"].get<int>(), 1) << j.dump();
  EXPECT_GT(j["readers"]["rfdi/plant/state"]["samples"].get<int>(), 0) << j.dump();

  ASSERT_EQ(sim(scenario_, dir_ + "/sim.json"), 0);
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  const Json a = without_run_fields(r), b = without_run_fields(Json::parse(slurp(dir_ + "/sim.json")));
  EXPECT_EQ(a, b) << first_difference(a, b);
  ASSERT_FALSE(b["responses"].empty());
  expect_nothing_dropped(r);
  EXPECT_EQ(slurp(dir_ + "/plant.log").find("fault injected by"), std::string::npos);
  EXPECT_EQ(slurp(dir_ + "/supervisor.log").find("acknowledged by"), std::string::npos);
}

// --- the operator ------------------------------------------------------------------------------

// With the operator's credentials the console works on a secured system: an injection whose onset
// is ahead is the configured fault (the lockstep report equals rfdi sim's with it on the command
// line), the alert it raises is listed and acknowledged.
TEST_F(Secured, TheOperatorInjectsListsAndAcknowledges) {
  const std::vector<std::string> base = {"--config", "deploy/scenarios/fault_free.pbtxt", "--duration", "20"};
  const std::string fault = "joint=1,type=ramp,onset=9,slope=0.3";
  std::vector<std::string> recorded = secure(base);
  recorded.insert(recorded.end(), {"--record", dir_ + "/run.mcap"});
  const pid_t run = start_run(recorded, dir_ + "/run.json");
  // Injected once the run is going: the recorder is up then (a command answered before the
  // recorder exists is in the recording only through the plant's answer, rfdi/plant/injected).
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 20000 steps", 120s)) << slurp(dir_ + "/run.out");
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "inject", "--fault", fault, "--domain", d(), "--wait", "30",
                             "--secure", creds_},
                            dir_ + "/inject.out"),
                     40s),
            0)
      << slurp(dir_ + "/inject.out");
  EXPECT_NE(slurp(dir_ + "/inject.out").find("fault injected: joint 1 ramp from step 9000 "), std::string::npos)
      << slurp(dir_ + "/inject.out");
  ASSERT_TRUE(wait_for_log(dir_ + "/supervisor.log", "alert 1 ", 120s)) << slurp(dir_ + "/run.out");
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "alerts", "--domain", d(), "--secure", creds_}, dir_ + "/alerts.out"), 30s), 0)
      << slurp(dir_ + "/alerts.out");
  EXPECT_NE(slurp(dir_ + "/alerts.out").find("#1 "), std::string::npos) << slurp(dir_ + "/alerts.out");
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "ack", "1", "--who", "tester", "--domain", d(), "--secure", creds_},
                            dir_ + "/ack.out"),
                     30s),
            0)
      << slurp(dir_ + "/ack.out");
  EXPECT_NE(slurp(dir_ + "/ack.out").find("alert 1 acknowledged by tester"), std::string::npos);
  ASSERT_EQ(wait_for(run, 300s), 0) << slurp(dir_ + "/run.out");

  std::vector<std::string> with_fault = base;
  with_fault.insert(with_fault.end(), {"--fault", fault});
  ASSERT_EQ(sim(with_fault, dir_ + "/sim.json"), 0);
  Json b = without_run_fields(Json::parse(slurp(dir_ + "/sim.json")));
  ASSERT_FALSE(b["alerts"].empty());
  ASSERT_EQ(b["alerts"][0]["id"], 1);
  b["alerts"][0]["acknowledged"] = true;  // what the operator did, and the simulation cannot
  const Json a = without_run_fields(Json::parse(slurp(dir_ + "/run.json")));
  EXPECT_EQ(a, b) << first_difference(a, b);

  // The recorder's permissions grant every topic: the injection and the acknowledgement are in
  // the recording, one message each, beside the streams.
  ASSERT_EQ(wait_for(helper({rfdi_bin(), "mcap-info", "--json", dir_ + "/run.mcap"}, dir_ + "/info.out"), 30s), 0)
      << slurp(dir_ + "/info.out");
  const Json info = Json::parse(slurp(dir_ + "/info.out"));
  EXPECT_TRUE(info["complete"].get<bool>());
  std::map<std::string, int> count;
  for (const Json& c : info["channels"]) count[c["topic"]] = c["messages"];
  EXPECT_EQ(count["rfdi/plant/inject"], 1) << info.dump();
  EXPECT_EQ(count["rfdi/operator/ack"], 1) << info.dump();
  EXPECT_EQ(count["rfdi/plant/state"], 20000) << info.dump();
  EXPECT_GT(count["rfdi/detector/detection"], 0) << info.dump();
}

// The browser console secured (its own identity, `console`, in rights.txt): it is served the
// secured system's health, states, residuals, diagnoses and alerts, and its Acknowledge (the
// page's POST /ack) reaches the supervisor, which confirms it to the console and the report.
// Read here as the page reads it, over HTTP: the server-sent events of /events.
TEST_F(Secured, TheWebConsoleSeesTheSecuredRunAndAcknowledges) {
  // Lockstep: every event comes whatever the load (a secured realtime run on a loaded machine
  // loses steps, and with them the detection). Each reader the console adds slows a secured
  // lockstep step (to about 2-3.5 ms): 8 s of run.
  const pid_t run = start_run(secure({"--fault", "joint=2,type=free_swinging,onset=2", "--duration", "8", "--set",
                                      "supervisor.apply_responses=false"}),
                              dir_ + "/run.json");
  const int port = 18600 + domain_;
  const pid_t console = helper({rfdi_bin(), "console", "--domain", d(), "--port", std::to_string(port),
                                "--secure", creds_},
                               dir_ + "/console.out");
  ASSERT_TRUE(wait_for_log(dir_ + "/console.out", "rfdi console: http://", 30s)) << slurp(dir_ + "/console.out");

  // The events as they come, until `done` says enough or 90 s pass; reconnects if the stream
  // stops (a read timeout while the secured handshakes finish).
  std::map<std::string, int> count;
  std::set<std::string> alive;
  Json alert1;  // the latest update of alert 1
  bool acked = false;
  const auto deadline = std::chrono::steady_clock::now() + 90s;
  const auto read_events = [&](const std::function<bool()>& done) {
    std::string buffer;
    while (!done() && std::chrono::steady_clock::now() < deadline) {
      httplib::Client cli("127.0.0.1", port);
      cli.set_read_timeout(3, 0);
      cli.Get("/events", [&](const char* data, size_t len) {
        buffer.append(data, len);
        for (size_t end; (end = buffer.find("\n\n")) != std::string::npos; buffer.erase(0, end + 2)) {
          const std::string block = buffer.substr(0, end);
          const auto ev = block.find("event: "), da = block.find("\ndata: ");
          if (ev != 0 || da == std::string::npos) continue;
          const std::string name = block.substr(7, da - 7);
          const Json j = Json::parse(block.substr(da + 7));
          ++count[name];
          if (name == "services") {
            for (const auto& svc : j["services"]) {
              if (svc["alive"].get<bool>()) alive.insert(svc["name"].get<std::string>());
            }
          }
          if (name == "alert" && j["id"] == 1) alert1 = j;
        }
        return !done() && std::chrono::steady_clock::now() < deadline;
      });
      buffer.clear();
      std::this_thread::sleep_for(100ms);  // before connecting again
    }
  };
  read_events([&] {
    return alive.size() >= 6 && count["state"] > 0 && count["residual"] > 0 && count["diagnosis"] > 0 &&
           !alert1.is_null();
  });
  ASSERT_FALSE(alert1.is_null()) << "no alert 1 in " << Json(count).dump() << "\n" << slurp(dir_ + "/console.out");
  EXPECT_EQ(alert1["text"].get<std::string>().rfind("joint 2: fault detected", 0), 0u) << alert1.dump();
  EXPECT_EQ(alive.size(), 6u) << Json(alive).dump();
  EXPECT_GT(count["state"], 0);
  EXPECT_GT(count["residual"], 0);

  httplib::Client post("127.0.0.1", port);
  const auto res = post.Post("/ack", Json{{"id", 1}, {"who", "secured-page"}}.dump(), "application/json");
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 202) << res->body;
  read_events([&] { return (acked = alert1["acknowledged"].get<bool>()); });
  EXPECT_TRUE(acked) << alert1.dump();
  EXPECT_EQ(alert1["acknowledged_by"], "secured-page") << alert1.dump();
  EXPECT_GT(count["diagnosis"], 0) << Json(count).dump();

  ASSERT_EQ(wait_for(run, 300s), 0) << slurp(dir_ + "/run.out");
  EXPECT_TRUE(wait_for_log(dir_ + "/supervisor.log", "alert 1 acknowledged by secured-page", 1s));
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  ASSERT_FALSE(r["alerts"].empty());
  EXPECT_TRUE(r["alerts"][0]["acknowledged"].get<bool>()) << r["alerts"][0].dump();
  expect_nothing_dropped(r);
  kill(console, SIGTERM);
  EXPECT_EQ(wait_for(console, 10s), 0) << slurp(dir_ + "/console.out");
  std::printf("secured console: %s\n", Json(count).dump().c_str());
}

// --- credentials that cannot be read -------------------------------------------------------------

TEST_F(Secured, MissingCredentialsAreRefusedBeforeAnythingStarts) {
  ASSERT_EQ(unlink((creds_ + "/detector/key.pem").c_str()), 0);
  EXPECT_EQ(wait_for(start_run(secure({"--duration", "1"}), dir_ + "/run.json"), 30s), 2);
  const std::string out = slurp(dir_ + "/run.out");
  EXPECT_NE(out.find(creds_ + "/detector/key.pem: No such file or directory"), std::string::npos) << out;
  EXPECT_NE(out.find("private key of identity 'detector'"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir_ + "/services.txt")) << "services were started";

  // A service started by hand says the same (exit 2).
  EXPECT_EQ(wait_for(helper({bin_dir() + "/rfdi-detector", "--domain", d(), "--secure", creds_},
                            dir_ + "/detector.out"),
                     30s),
            2);
  EXPECT_NE(slurp(dir_ + "/detector.out").find("detector/key.pem"), std::string::npos)
      << slurp(dir_ + "/detector.out");

  // The console: no such directory, an identity that is not there, one that cannot be a name.
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"alerts", "--secure", dir_ + "/nowhere"}, dir_ + "/nowhere: No such file or directory"},
      {{"ack", "1", "--secure", creds_, "--identity", "alice"}, creds_ + "/alice/cert.pem: No such file"},
      {{"inject", "--fault", "joint=1,type=locked", "--secure", creds_, "--identity", "../plant"},
       "security identity '../plant': expected"},
  };
  for (const auto& [cmd, message] : bad) {
    std::vector<std::string> a = {rfdi_bin()};
    a.insert(a.end(), cmd.begin(), cmd.end());
    a.insert(a.end(), {"--domain", d()});
    EXPECT_EQ(wait_for(helper(a, dir_ + "/console.out"), 30s), 2) << cmd[0];
    EXPECT_NE(slurp(dir_ + "/console.out").find(message), std::string::npos) << slurp(dir_ + "/console.out");
  }
}

}  // namespace
