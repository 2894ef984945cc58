// The harness of the system tests: starting `rfdi run` and helper processes, waiting on them
// with bounded timeouts, reading their logs and reports, and the fixture that gives each test its
// own DDS domain and checks afterwards that no service outlived the run and that no Fast DDS
// shared-memory file was left behind (the tests run one at a time: RUN_SERIAL).
#pragma once

#include <gtest/gtest.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "services/rfdi/shm.h"

namespace rfdi::systest {

using Json = nlohmann::json;
using namespace std::chrono_literals;

inline std::string rfdi_bin() {
  const char* b = std::getenv("RFDI_BIN");
  return b != nullptr ? b : "build/rfdi";
}
inline std::string bin_dir() {
  const std::string b = rfdi_bin();
  return b.substr(0, b.rfind('/'));
}

// Built with the sanitizers (./deploy/test.sh --sanitize): the services run several times slower
// and cannot hold 1 kHz on two cores, so a realtime test runs its scenario (every line of it
// under the sanitizers) and checks what does not depend on the pace; its timing assertions are
// the plain build's.
bool sanitized() { return std::getenv("RFDI_SANITIZED") != nullptr; }
inline void note_sanitized(const char* what) {
  std::printf("sanitized build: %s not checked (the plain suite checks it)\n", what);
}
// For realtime tests about something other than the pace (alerts, restarts): under the sanitizers
// a slow service must not be taken for a lost one, nor the late answers for missed commands.
inline std::vector<std::string> with_sanitized_slack(std::vector<std::string> args) {
  if (sanitized()) {
    args.insert(args.end(), {"--set", "dds.service_timeout_ms=2000", "--set",
                             "plant.command_miss_limit=100000", "--set", "realtime.policy=other"});
  }
  return args;
}

inline int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

inline std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

inline std::vector<Json> log_lines(const std::string& path) {
  std::vector<Json> out;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    if (!line.empty()) out.push_back(Json::parse(line));
  }
  return out;
}

// The first log line whose message contains `text` and whose mono_ns is after `after`.
inline const Json* find_line(const std::vector<Json>& lines, const std::string& text, int64_t after = 0) {
  for (const auto& l : lines) {
    if (l["mono_ns"].get<int64_t>() > after && l["msg"].get<std::string>().find(text) != std::string::npos) {
      return &l;
    }
  }
  return nullptr;
}

inline bool alive(pid_t pid) {
  if (kill(pid, 0) != 0) return false;
  const std::string stat = slurp("/proc/" + std::to_string(pid) + "/stat");
  const auto p = stat.rfind(')');
  return p == std::string::npos || stat.size() < p + 3 || stat[p + 2] != 'Z';
}

// Starts argv with stdout and stderr to `out`.
inline pid_t start(const std::vector<std::string>& argv, const std::string& out) {
  const pid_t pid = fork();
  if (pid == 0) {
    FILE* f = std::fopen(out.c_str(), "w");
    if (f != nullptr) {
      dup2(fileno(f), 1);
      dup2(fileno(f), 2);
    }
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  return pid;
}

// Waits for pid; after `timeout` kills it (its services die with it) and returns -1.
inline int wait_for(pid_t pid, std::chrono::seconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  int st = 0;
  while (std::chrono::steady_clock::now() < until) {
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    std::this_thread::sleep_for(20ms);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &st, 0);
  return -1;
}

inline Json without_run_fields(Json r) {
  r.erase("timing");
  r.erase("mode");
  return r;
}

inline std::string first_difference(const Json& a, const Json& b) {
  for (auto it = a.begin(); it != a.end(); ++it) {
    if (!b.contains(it.key())) return it.key() + " missing from the second";
    if (b[it.key()] != it.value()) {
      return it.key() + ":\n  " + it.value().dump() + "\n  " + b[it.key()].dump();
    }
  }
  return b.size() == a.size() ? "" : "the second has more keys";
}

class System : public ::testing::Test {
 protected:
  void SetUp() override {
    shm_before_ = rfdi::fastdds_shm_files();
    char tmpl[] = "/tmp/rfdi-test-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    domain_ = 100 + static_cast<int>(std::hash<std::string>{}(name) % 120);
  }

  void TearDown() override {
    // A test that failed half-way may leave its rfdi run going: kill it (its services die with
    // it, PR_SET_PDEATHSIG) before looking for survivors.
    for (pid_t p : runs_) {
      if (waitpid(p, nullptr, WNOHANG) == 0) {
        kill(p, SIGKILL);
        waitpid(p, nullptr, 0);
        std::this_thread::sleep_for(500ms);
      }
    }
    for (pid_t p : helpers_) {
      if (waitpid(p, nullptr, WNOHANG) == 0) {
        kill(p, SIGKILL);
        waitpid(p, nullptr, 0);
      }
    }
    std::set<pid_t> pids(helpers_.begin(), helpers_.end());
    // Services killed with their rfdi run take a moment to go.
    const auto until = std::chrono::steady_clock::now() + 3s;
    for (const auto& [name, pid] : services()) {
      while (alive(pid) && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(20ms);
    }
    for (const auto& [name, pid] : services()) {
      EXPECT_FALSE(alive(pid)) << "rfdi-" << name << " (pid " << pid << ") outlived the run";
      if (alive(pid)) kill(pid, SIGKILL);
      pids.insert(pid);
    }
    std::set<std::string> created;
    for (const auto& n : rfdi::fastdds_shm_files()) {
      if (shm_before_.count(n) == 0) created.insert(n);
    }
    // The helpers (rogue, consoles) are the test's own, and Fast DDS leaves a port file (and its
    // mutex) behind even on a clean exit: remove those, the ports of this domain nobody holds a
    // lock on. Anything else left (a segment, a lock file) fails the check below; rfdi run must
    // have cleaned after its services itself.
    if (!helpers_.empty()) {
      std::set<std::string> clean_ports;
      for (const auto& n : created) {
        const bool port = n.rfind("fastrtps_port", 0) == 0 || n.rfind("sem.fastrtps_port", 0) == 0;
        const std::string stem = n.rfind("sem.", 0) == 0 ? n.substr(4, n.size() - 10) : n;
        if (port && !created.count(stem + "_el") && !created.count(stem + "_sl")) {
          clean_ports.insert(n);
        }
      }
      rfdi::remove_run_shm(clean_ports, domain_, {});
    }
    std::string left;
    for (const auto& n : rfdi::fastdds_shm_files()) {
      if (shm_before_.count(n) == 0) left += " " + n;
    }
    EXPECT_TRUE(left.empty()) << "shared-memory files left behind:" << left;
    rfdi::remove_run_shm(created, domain_, pids);  // do not hand them to the next test
  }

  std::map<std::string, pid_t> services() const {
    std::map<std::string, pid_t> out;
    std::ifstream f(dir_ + "/services.txt");
    std::string name;
    pid_t pid = 0;
    while (f >> name >> pid) out[name] = pid;
    return out;
  }

  pid_t start_run(const std::vector<std::string>& extra, const std::string& report) {
    runs_.push_back(start(run_args(extra, report), dir_ + "/run.out"));
    return runs_.back();
  }

  // A run that tests nothing (a stall of the machine stopped it first) set aside for a second
  // attempt: the run directory's files, but those named in `keep`, moved into attempt1/.
  // The first alert of a report that says a watcher lost a live service ("... stopped
  // answering"), or "" if none: in a run that tests something else, the mark of a machine stall
  // past the loss timeout, which stops the arm (the tests that meet it run once more).
  static std::string stall_stop(const Json& report) {
    for (const auto& a : report["alerts"]) {
      const std::string text = a["text"].get<std::string>();
      if (text.find("stopped answering") != std::string::npos) return text;
    }
    return "";
  }

  void set_aside_first_attempt(const std::vector<std::string>& keep = {}) {
    const std::filesystem::path old = std::filesystem::path(dir_) / "attempt1";
    std::filesystem::create_directory(old);
    for (const auto& e : std::filesystem::directory_iterator(dir_)) {
      const std::string n = e.path().filename().string();
      if (e.is_regular_file() && std::find(keep.begin(), keep.end(), n) == keep.end()) {
        std::filesystem::rename(e.path(), old / n);
      }
    }
  }

  // Why a run did not start, for a failed wait on its step 0 (the plant gives up after 60 s, so
  // a test waits 45 s and asks while every service is still there): rfdi run's output, what
  // discovery shows of each service's endpoints (rfdi topics), and the last lines of each log.
  std::string why_not_started() {
    std::string out = slurp(dir_ + "/run.out");
    const std::string topics = dir_ + "/topics-at-failure.out";
    wait_for(helper({rfdi_bin(), "topics", "--domain", std::to_string(domain_), "--json"}, topics),
             std::chrono::seconds(20));
    out += "\n--- rfdi topics:\n" + slurp(topics);
    for (const char* s : {"plant", "controller", "detector", "identifier", "supervisor", "recorder"}) {
      const std::string log = slurp(dir_ + "/" + s + ".log");
      out += "\n--- " + std::string(s) + ".log (end):\n" + log.substr(log.size() > 1500 ? log.size() - 1500 : 0);
    }
    return out;
  }

  // A process of the test's own (console, rogue): cleaned up after it.
  pid_t helper(const std::vector<std::string>& argv, const std::string& out) {
    helpers_.push_back(start(argv, out));
    return helpers_.back();
  }

  std::vector<std::string> run_args(const std::vector<std::string>& extra,
                                    const std::string& report) const {
    std::vector<std::string> a = {rfdi_bin(), "run", "--domain", std::to_string(domain_),
                                  "--run-dir", dir_, "--report", report};
    a.insert(a.end(), extra.begin(), extra.end());
    // Sanitized, a service that overruns every step would hold a CPU at SCHED_FIFO and starve the
    // rest of the run: the sanitized suite runs realtime in the normal class (the plain suite at
    // SCHED_FIFO, the default).
    if (sanitized()) a.insert(a.end(), {"--set", "realtime.policy=other"});
    return a;
  }

  int sim(const std::vector<std::string>& extra, const std::string& report) const {
    std::vector<std::string> a = {rfdi_bin(), "sim", "--report", report};
    a.insert(a.end(), extra.begin(), extra.end());
    return wait_for(start(a, dir_ + "/sim.out"), 120s);
  }

  // Waits until `log` has a line containing `text`; false after `timeout`.
  bool wait_for_log(const std::string& log, const std::string& text, std::chrono::seconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      if (slurp(log).find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(50ms);
    }
    return false;
  }

  // Waits for a line of the JSON log `log` with `text` in its message logged after `after`
  // (mono_ns); returns it, or null at the timeout.
  std::optional<Json> wait_for_log_line(const std::string& log, const std::string& text, int64_t after,
                                        std::chrono::seconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      std::istringstream in(slurp(log));
      for (std::string line; std::getline(in, line);) {
        if (line.find(text) == std::string::npos) continue;
        // The last line may be half written: it is read again next time.
        const Json l = Json::parse(line, nullptr, false);
        if (l.is_object() && l.value("mono_ns", int64_t{-1}) > after &&
            l.value("msg", std::string()).find(text) != std::string::npos) {
          return l;
        }
      }
      std::this_thread::sleep_for(50ms);
    }
    return std::nullopt;
  }

  std::set<std::string> shm_before_;
  std::string dir_;
  int domain_ = 0;
  std::vector<pid_t> helpers_, runs_;
};

}  // namespace rfdi::systest
