// rfdi on several hosts: three network namespaces joined by veth through a bridge, made and
// removed by the test (as root), with addresses in the loopback range only (127.200.D.0/24, D the
// test's domain), so nothing of it can reach or collide with a real network.
//   a: plant + controller      b: detector + identifier (+ the discovery server)      c: supervisor + recorder
// Each service is started in its namespace with `ip netns exec` (which execs it: the pid is the
// service's). Within a namespace the services share memory; between namespaces Fast DDS sees
// different hosts (its host id comes from the interfaces' addresses) and talks UDP.
// Each namespace's loopback is up (a host's datagrams to its own addresses go through it), with
// its local route narrowed from 127.0.0.0/8 to 127.0.0.1: the wide one would take every
// 127.200.D.x address for the namespace's own. `route_localnet` lets 127/8 on the veths.
//
// Without a discovery server the services use the built-in default profile (shared memory and
// UDP, multicast discovery); with one, deploy/dds/udp.xml pointed at the server in b; secured,
// deploy/dds/secure.xml with the hosts' addresses as its initial peers.
#include "tests/system/harness.h"

namespace rfdi::systest {
namespace {

// The namespaces, the bridge and the veths; removed by the destructor, whatever happened.
class Hosts {
 public:
  Hosts(int domain, std::string dir) : d_(std::to_string(domain)), dir_(std::move(dir)) {
    remove();  // what a killed earlier run of this test left
    std::string s = "set -e\n";
    s += "ip netns add " + ns("hub") + "\n";
    s += "ip -n " + ns("hub") + " link add br0 type bridge\n";
    s += "ip -n " + ns("hub") + " link set br0 up\n";
    for (const char* h : {"a", "b", "c"}) {
      const std::string in = "r" + d_ + h, out = "r" + d_ + h + "h";
      s += "ip netns add " + ns(h) + "\n";
      s += "ip link add " + in + " type veth peer name " + out + "\n";
      s += "ip link set " + in + " netns " + ns(h) + "\n";
      s += "ip link set " + out + " netns " + ns("hub") + "\n";
      s += "ip -n " + ns("hub") + " link set " + out + " master br0 up\n";
      for (const std::string conf : {"all", in.c_str()}) {  // /proc/sys/net is the namespace's own
        s += "ip netns exec " + ns(h) + " sh -c 'echo 1 > /proc/sys/net/ipv4/conf/" + conf + "/route_localnet'\n";
      }
      s += "ip -n " + ns(h) + " addr add " + address(h) + "/24 dev " + in + "\n";
      s += "ip -n " + ns(h) + " link set " + in + " up\n";
      s += "ip -n " + ns(h) + " route add 224.0.0.0/4 dev " + in + "\n";  // discovery's multicast
      s += "ip -n " + ns(h) + " link set lo up\n";
      s += "ip -n " + ns(h) + " route del local 127.0.0.0/8 dev lo table local\n";
      s += "ip -n " + ns(h) + " route replace local 127.0.0.1 dev lo table local\n";
    }
    ok_ = shell(s, "netns.out") == 0;
  }
  ~Hosts() { remove(); }
  Hosts(const Hosts&) = delete;
  Hosts& operator=(const Hosts&) = delete;

  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] std::string ns(const std::string& h) const { return "rfdi" + d_ + h; }
  [[nodiscard]] std::string address(const std::string& h) const {
    return "127.200." + d_ + "." + std::to_string(1 + (h[0] - 'a'));
  }
  // `argv` run in host h's namespace.
  [[nodiscard]] std::vector<std::string> in(const std::string& h, const std::vector<std::string>& argv) const {
    std::vector<std::string> a = {"/usr/sbin/ip", "netns", "exec", ns(h)};
    a.insert(a.end(), argv.begin(), argv.end());
    return a;
  }
  // Cuts (or heals) every datagram between a and c, both ways; b still reaches both.
  int partition(bool on) {
    const std::string op = on ? "add" : "del";
    return shell("set -e\nip -n " + ns("a") + " route " + op + " blackhole " + address("c") + "/32\n" +
                     "ip -n " + ns("c") + " route " + op + " blackhole " + address("a") + "/32\n",
                 on ? "partition.out" : "heal.out");
  }

 private:
  int shell(const std::string& script, const std::string& out) const {
    return wait_for(start({"/bin/sh", "-c", script}, dir_ + "/" + out), 30s);
  }
  void remove() const {
    // Removing a namespace removes its end of each veth, and with it the other end.
    shell("for n in a b c hub; do ip netns del " + ns("") + "$n 2>/dev/null; done; true", "netns-del.out");
  }

  std::string d_, dir_;
  bool ok_ = false;
};

struct Placement {
  const char* service;
  const char* host;
};
constexpr Placement kPlacement[] = {{"plant", "a"},      {"controller", "a"}, {"detector", "b"},
                                    {"identifier", "b"}, {"supervisor", "c"}, {"recorder", "c"}};

class SeveralHosts : public System, public ::testing::WithParamInterface<const char*> {
 protected:
  void SetUp() override {
    System::SetUp();
    if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
    // Domains of its own (60-79), apart from system_test's (100-219) and security_test's (40-59).
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    domain_ = 60 + static_cast<int>(std::hash<std::string>{}(name) % 20);
    hosts_ = std::make_unique<Hosts>(domain_, dir_);
    ASSERT_TRUE(hosts_->ok()) << slurp(dir_ + "/netns.out");
    if (std::string(GetParam()) == "secured") {
      // DDS Security across the hosts: deploy/dds/secure.xml (discovery by unicast, no multicast)
      // with the three hosts' addresses as initial peers instead of the loopback's.
      std::string xml = slurp("deploy/dds/secure.xml");
      const auto cut = [&](const std::string& open, const std::string& close, const std::string& with) {
        const auto a = xml.find(open), b = xml.find(close, a);
        if (a == std::string::npos || b == std::string::npos) return false;
        xml.replace(a, b + close.size() - a, with);
        return true;
      };
      std::string peers = "<initialPeersList>";
      for (const char* h : {"a", "b", "c"}) {
        peers += "<locator><udpv4><address>" + hosts_->address(h) + "</address></udpv4></locator>";
      }
      peers += "</initialPeersList>";
      ASSERT_TRUE(cut("<interfaceWhiteList>", "</interfaceWhiteList>", ""));
      ASSERT_TRUE(cut("<initialPeersList>", "</initialPeersList>", peers));
      ASSERT_TRUE(cut("<metatrafficUnicastLocatorList>", "</metatrafficUnicastLocatorList>", ""));
      profile_ = dir_ + "/secure-hosts.xml";
      std::ofstream(profile_) << xml;
      creds_ = dir_ + "/credentials";
      ASSERT_EQ(wait_for(start({"/bin/bash", "deploy/security/make-credentials.sh", "--days", "2", creds_},
                               dir_ + "/credentials.out"),
                         60s),
                0)
          << slurp(dir_ + "/credentials.out");
    }
    if (std::string(GetParam()) == "server") {
      std::string xml = slurp("deploy/dds/udp.xml");
      const std::string from = "<address>127.0.0.1</address>";
      const auto at = xml.find(from);
      ASSERT_NE(at, std::string::npos);
      xml.replace(at, from.size(), "<address>" + hosts_->address("b") + "</address>");
      profile_ = dir_ + "/udp.xml";
      std::ofstream(profile_) << xml;
      server_ = helper(hosts_->in("b", {"/usr/bin/fast-discovery-server", "-i", "0", "-l", hosts_->address("b"),
                                        "-p", "11811"}),
                       dir_ + "/server.out");
      ASSERT_TRUE(wait_for_log(dir_ + "/server.out", "Server Addresses", 10s)) << slurp(dir_ + "/server.out");
    }
  }

  void TearDown() override {
    stop_services();
    if (server_ > 0 && waitpid(server_, nullptr, WNOHANG) == 0) {
      kill(server_, SIGINT);  // asked, it removes its shared-memory files itself
      EXPECT_EQ(wait_for(server_, 10s), 0) << slurp(dir_ + "/server.out");
    }
    System::TearDown();
    hosts_.reset();
  }

  // The six services, each in its host's namespace, with `args` (and the profile).
  void start_services(const std::vector<std::string>& args) {
    std::ofstream list(dir_ + "/services.txt");
    for (const auto& [service, host] : kPlacement) {
      std::vector<std::string> argv = {bin_dir() + "/rfdi-" + service, "--log-json",
                                       dir_ + "/" + service + ".log", "--domain", std::to_string(domain_)};
      argv.insert(argv.end(), args.begin(), args.end());
      if (!profile_.empty()) argv.insert(argv.end(), {"--profile", profile_});
      if (!creds_.empty()) argv.insert(argv.end(), {"--secure", creds_});
      if (std::string(service) == "recorder") argv.insert(argv.end(), {"--report", dir_ + "/run.json"});
      pids_[service] = helper(hosts_->in(host, argv), dir_ + "/" + service + ".out");
      list << service << " " << pids_[service] << "\n";
    }
  }
  // The recorder ends by itself when it has the plant's last step; the others are stopped as
  // rfdi run stops them.
  void stop_services() {
    for (const auto& [name, pid] : pids_) {
      if (name != "recorder" && waitpid(pid, nullptr, WNOHANG) == 0) kill(pid, SIGTERM);
    }
    for (const auto& [name, pid] : pids_) {
      if (name != "recorder" && waitpid(pid, nullptr, WNOHANG) == 0) {
        EXPECT_EQ(wait_for(pid, 10s), 0) << name << ": " << slurp(dir_ + "/" + name + ".out");
      }
    }
    pids_.clear();
  }

  // Every service stopped (the recorder too) and the attempt's files moved to attempt1/, for a
  // second attempt; the profile, credentials and the server's output stay.
  void restart_services() {
    if (waitpid(pids_["recorder"], nullptr, WNOHANG) == 0) kill(pids_["recorder"], SIGTERM);
    wait_for(pids_["recorder"], 30s);
    for (const auto& [name, pid] : pids_) {
      if (waitpid(pid, nullptr, WNOHANG) == 0) kill(pid, SIGTERM);
      wait_for(pid, 10s);
    }
    pids_.clear();
    set_aside_first_attempt({"udp.xml", "secure-hosts.xml", "server.out"});
  }

  std::unique_ptr<Hosts> hosts_;
  std::string profile_, creds_;
  pid_t server_ = -1;
  std::map<std::string, pid_t> pids_;
};

// Lockstep across the three hosts: the report equals the in-process simulation's.
TEST_P(SeveralHosts, LockstepReportEqualsTheSimulation) {
  const std::vector<std::string> scenario = {"--config", "deploy/scenarios/fault_free.pbtxt", "--duration", "8",
                                             "--fault", "joint=2,type=free_swinging,onset=3"};
  start_services(scenario);
  bool started = wait_for_log(dir_ + "/plant.log", "running 8000 steps", 45s);
  if (!started && std::string(GetParam()) == "secured") {
    // Fast DDS 2.9.1 leaves a secured handshake unfinished now and then (README "Closed to
    // strangers": the plant then waits for the services it names until it gives up). Seen here in
    // one run of three across hosts. Once, the test starts the services again, and says so.
    std::printf("secured start stuck (%s): starting again; the first attempt's files are in %s/attempt1\n",
                slurp(dir_ + "/plant.log").substr(slurp(dir_ + "/plant.log").rfind("waiting for")).c_str(), dir_.c_str());
    restart_services();
    start_services(scenario);
    started = wait_for_log(dir_ + "/plant.log", "running 8000 steps", 45s);
  }
  ASSERT_TRUE(started) << slurp(dir_ + "/plant.log");
  ASSERT_EQ(wait_for(pids_["recorder"], 300s), 0) << slurp(dir_ + "/recorder.out");
  ASSERT_EQ(sim(scenario, dir_ + "/sim.json"), 0) << slurp(dir_ + "/sim.out");
  const Json run = Json::parse(slurp(dir_ + "/run.json"));
  EXPECT_TRUE(run["timing"]["complete"].get<bool>()) << run["timing"].dump();
  const Json a = without_run_fields(run), b = without_run_fields(Json::parse(slurp(dir_ + "/sim.json")));
  EXPECT_EQ(a, b) << first_difference(a, b);
  std::printf("%s: lockstep across three hosts, step period %s\n", GetParam(),
              run["timing"]["step_period_us"].dump().c_str());
}

// Realtime, advisory: once the fault is diagnosed, a 1 s partition between the supervisor's host
// and the plant's. The controller, beside the plant, loses the supervisor at its deadline
// (dds.service_timeout_ms), raises a critical alert and brings the arm to rest; the supervisor
// loses the plant and the controller. After the partition heals, every detection and every alert
// raised on any host is in the recorder's report, and the run ends by itself.
// Realtime secured on two cores does not keep 1 kHz (README "Closed to strangers"): the partition
// is tested with both discoveries, unsecured.
class PartitionedHosts : public SeveralHosts {};

TEST_P(PartitionedHosts, APartitionStopsTheArmAndLosesNoEvent) {
  // Sanitized, a service must be given seconds before it is taken for lost (with_sanitized_slack),
  // which a 1 s partition never reaches: the plain suite checks it.
  if (sanitized()) GTEST_SKIP() << "sanitized build: the partition's losses are checked by the plain suite";
  for (int attempt = 1;; ++attempt) {
    start_services({"--config", "deploy/scenarios/fault_free.pbtxt", "--mode", "realtime", "--duration", "10",
                    "--fault", "joint=2,type=free_swinging,onset=1", "--set", "supervisor.apply_responses=false"});
    ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "running 10000 steps", 60s)) << slurp(dir_ + "/plant.log");
    const bool diagnosed = wait_for_log(dir_ + "/supervisor.log", "alert 2 ", 30s);
    // A stall of the whole machine before the cut (a loaded one stops every service for tens of
    // milliseconds) is taken for a loss and stops the arm; the fault on a held arm is then never
    // seen. The test is about the partition: once, it runs the scenario again.
    const bool stalled = slurp(dir_ + "/controller.log").find("stopped answering") != std::string::npos ||
                         slurp(dir_ + "/supervisor.log").find("stopped answering") != std::string::npos;
    if (diagnosed && !stalled) break;
    ASSERT_TRUE(attempt == 1 && stalled) << "no diagnosis before the cut:\n" << slurp(dir_ + "/supervisor.log");
    std::printf("a stall of the machine stopped the arm before the partition: running again; the first "
                "attempt's files are in %s/attempt1\n", dir_.c_str());
    restart_services();
  }
  const int64_t t_cut = mono_ns();
  ASSERT_EQ(hosts_->partition(true), 0) << slurp(dir_ + "/partition.out");
  ASSERT_TRUE(wait_for_log(dir_ + "/controller.log", "supervisor stopped answering", 5s))
      << slurp(dir_ + "/controller.log");
  ASSERT_TRUE(wait_for_log(dir_ + "/plant.log", "arm at rest", 5s)) << slurp(dir_ + "/plant.log");
  // The partition lasts 1 s: the stimulus's own length, not a wait for something.
  std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t_cut)) + 1s);
  ASSERT_EQ(hosts_->partition(false), 0) << slurp(dir_ + "/heal.out");
  const int64_t t_heal = mono_ns();
  ASSERT_EQ(wait_for(pids_["recorder"], 90s), 0) << slurp(dir_ + "/recorder.out");

  const auto controller = log_lines(dir_ + "/controller.log");
  const Json* lost = find_line(controller, "supervisor stopped answering", t_cut);
  ASSERT_NE(lost, nullptr);
  const auto plant = log_lines(dir_ + "/plant.log");
  const Json* rest = find_line(plant, "arm at rest", t_cut);
  ASSERT_NE(rest, nullptr);
  const double lost_ms = ((*lost)["mono_ns"].get<int64_t>() - t_cut) * 1e-6;
  const double rest_ms = ((*rest)["mono_ns"].get<int64_t>() - t_cut) * 1e-6;
  std::printf("%s: partition: supervisor lost by the controller %.1f ms after the cut, arm at rest %.1f ms after\n",
              GetParam(), lost_ms, rest_ms);
  const Json r = Json::parse(slurp(dir_ + "/run.json"));
  // The controller's deadline (dds.service_timeout_ms, 50 ms) fires when it logs the loss; the
  // arm is at rest within 100 ms of that. (From the cut command the times include the command's
  // own start-up, tens of milliseconds on a loaded machine.)
  EXPECT_LE(rest_ms - lost_ms, 100.0) << (*rest)["msg"];
  EXPECT_GE(lost_ms, 50.0) << "the supervisor was declared lost before its deadline";

  // Every alert raised anywhere (supervisor, controller, plant: their logs) reached the recorder,
  // with its severity; the supervisor's losses of the plant and the controller among them.
  std::map<int64_t, std::string> raised;
  for (const char* s : {"supervisor", "controller", "plant"}) {
    for (const auto& l : log_lines(dir_ + "/" + s + ".log")) {
      const std::string m = l["msg"];
      if (m.rfind("alert ", 0) != 0 || m.find("acknowledged") != std::string::npos) continue;
      raised[std::stoll(m.substr(6))] = std::string(s) + ": " + m;
    }
  }
  std::map<int64_t, std::string> reported;
  for (const auto& a : r["alerts"]) reported[a["id"].get<int64_t>()] = a["text"];
  for (const auto& [id, line] : raised) {
    EXPECT_EQ(reported.count(id), 1u) << "alert " << id << " (" << line << ") is not in the report";
  }
  int supervisor_lost = 0, controller_lost = 0;
  for (const auto& [id, text] : reported) {
    supervisor_lost += text.rfind("supervisor stopped answering", 0) == 0;
    controller_lost += text.find("stopped answering") != std::string::npos;
  }
  EXPECT_EQ(supervisor_lost, 1) << r["alerts"].dump(1);
  EXPECT_GE(controller_lost, 2) << r["alerts"].dump(1);  // and the supervisor's of a's services
  // Every detection the detector logged is in the report.
  int detected = 0;
  for (const auto& l : log_lines(dir_ + "/detector.log")) {
    detected += l["msg"].get<std::string>().rfind("fault detected on joint", 0) == 0;
  }
  EXPECT_GE(detected, 1);
  EXPECT_EQ(static_cast<int>(r["detections"].size()), detected) << r["detections"].dump(1);
  std::printf("%s: healed %.0f ms after the cut; %zu alerts raised, %zu reported; complete=%s, %s\n", GetParam(),
              (t_heal - t_cut) * 1e-6, raised.size(), reported.size(), r["timing"]["complete"].dump().c_str(),
              r["timing"].dump().c_str());
}

INSTANTIATE_TEST_SUITE_P(Discovery, SeveralHosts, ::testing::Values("multicast", "server", "secured"));
INSTANTIATE_TEST_SUITE_P(Discovery, PartitionedHosts, ::testing::Values("multicast", "server"));

}  // namespace
}  // namespace rfdi::systest
