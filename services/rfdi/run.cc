#include "services/rfdi/run.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <thread>
#include <vector>

#include <google/protobuf/text_format.h>

#include "common/config/config.h"
#include "common/dds/names.h"
#include "common/dds/security.h"
#include "common/report/output.h"
#include "services/rfdi/shm.h"

namespace rfdi {
namespace {

using Clock = std::chrono::steady_clock;

struct Child {
  std::string name;
  pid_t pid = -1;
  bool running = false;
  int status = 0;
  double cpu_s = 0.0;  // user + system, once it has exited
  long peak_rss_kib = 0;  // its resident set's high-water mark (shared pages included)
};

void account(Child& c, int st, const rusage& ru) {
  c.running = false;
  c.status = st;
  c.cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
            static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
  c.peak_rss_kib = ru.ru_maxrss;
}

std::string describe(const Child& c) {
  const std::string who = "rfdi-" + c.name + " (pid " + std::to_string(c.pid) + ")";
  if (WIFSIGNALED(c.status)) {
    return who + " was killed by signal " + std::to_string(WTERMSIG(c.status)) + " (" +
           strsignal(WTERMSIG(c.status)) + ")";
  }
  return who + " exited with status " + std::to_string(WEXITSTATUS(c.status));
}

// Realtime: the plant and the controller (the 1 kHz loop) run at nice -10, so the estimators and
// the recorder, which are not paced and catch up by draining several samples at once, do not
// make the loop miss steps. Each service then sets realtime { } for itself (SCHED_FIFO by
// default, services/common/service.cc); the niceness is what is left where it may not.
void set_niceness(const std::string& name) {
  int nice = 0;
  if (name == dds::service::kPlant || name == dds::service::kController) nice = -10;
  if (name == dds::service::kSupervisor) nice = -5;  // the watchdog of the others
  if (nice != 0 && setpriority(PRIO_PROCESS, 0, nice) != 0) {
    std::fprintf(stderr, "rfdi run: rfdi-%s runs at the default priority (%s)\n", name.c_str(),
                 std::strerror(errno));
  }
}

pid_t spawn(const std::vector<std::string>& argv, const sigset_t& blocked, const std::string& name,
            bool realtime) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid != 0) return pid;
  // Child: die with rfdi run, take default signal handling, run the service.
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (getppid() != parent) _exit(127);
  setpgid(0, 0);  // Ctrl-C reaches rfdi run only; it stops the services in order
  sigprocmask(SIG_UNBLOCK, &blocked, nullptr);
  if (realtime) set_niceness(name);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  execv(args[0], args.data());
  std::fprintf(stderr, "rfdi run: cannot start %s: %s\n", args[0], std::strerror(errno));
  _exit(127);
}

// Reaps every child that has exited; returns those that did.
std::vector<Child*> reap(std::vector<Child>& children) {
  std::vector<Child*> out;
  for (auto& c : children) {
    if (!c.running) continue;
    int st = 0;
    rusage ru{};
    if (wait4(c.pid, &st, WNOHANG, &ru) == c.pid) {
      account(c, st, ru);
      out.push_back(&c);
    }
  }
  return out;
}

void stop_all(std::vector<Child>& children) {
  for (auto& c : children) {
    if (c.running) kill(c.pid, SIGTERM);
  }
  const auto give_up = Clock::now() + std::chrono::seconds(3);
  while (Clock::now() < give_up) {
    reap(children);
    bool any = false;
    for (auto& c : children) any |= c.running;
    if (!any) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (auto& c : children) {
    if (!c.running) continue;
    std::cerr << "rfdi run: rfdi-" << c.name << " (pid " << c.pid
              << ") did not stop within 3 s: killing it\n";
    kill(c.pid, SIGKILL);
    int st = 0;
    rusage ru{};
    wait4(c.pid, &st, 0, &ru);
    account(c, st, ru);
  }
}

std::string self_dir() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  std::string p(buf, static_cast<size_t>(n));
  return p.substr(0, p.rfind('/'));
}

bool file_exists(const std::string& p) {
  struct stat st {};
  return stat(p.c_str(), &st) == 0;
}

// One rfdi run per domain on a host: two would cross-talk (each service would see two plants,
// two supervisors). The lock is held (flock) for the whole run, and by the janitor after it.
// Returns the lock's descriptor, or -1 with `why` set.
int lock_domain(int domain, std::string& why) {
  const std::string path = "/tmp/rfdi-domain-" + std::to_string(domain) + ".lock";
  const int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (fd < 0) {
    why = "cannot open " + path + ": " + std::strerror(errno);
    return -1;
  }
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    char buf[32] = {};
    const ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
    const std::string holder = n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string("?");
    why = "domain " + std::to_string(domain) + " is in use by another rfdi run (pid " +
          holder.substr(0, holder.find('\n')) + ", lock " + path +
          "): give this run a domain of its own (--domain)";
    close(fd);
    return -1;
  }
  const std::string me = std::to_string(getpid()) + "\n";
  if (ftruncate(fd, 0) != 0 || pwrite(fd, me.data(), me.size(), 0) < 0) {
    // The pid in the file is only for the message above; the lock is what counts.
  }
  return fd;
}

// The janitor: a child that outlives a killed rfdi run. rfdi run tells it every service's pid
// through a pipe and, when it has cleaned up itself, "done". If the pipe closes without "done"
// (rfdi run was killed; its services die with it, PR_SET_PDEATHSIG), the janitor waits for those
// pids to be gone and removes the shared-memory files the run created, then exits; it holds the
// domain lock until then, so no run starts on the domain before the files are gone.
pid_t start_janitor(int& pipe_out, const std::set<std::string>& shm_before, int domain) {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return -1;
  const pid_t pid = fork();
  if (pid != 0) {
    close(fds[0]);
    pipe_out = fds[1];
    return pid;
  }
  close(fds[1]);
  setpgid(0, 0);
  std::set<pid_t> pids;
  std::string buf, line;
  bool done = false;
  char chunk[256];
  for (;;) {
    const ssize_t n = read(fds[0], chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    buf.append(chunk, static_cast<size_t>(n));
    size_t nl;
    while ((nl = buf.find('\n')) != std::string::npos) {
      line = buf.substr(0, nl);
      buf.erase(0, nl + 1);
      if (line == "done") done = true;
      else if (!line.empty()) pids.insert(static_cast<pid_t>(std::atol(line.c_str())));
    }
  }
  if (done) _exit(0);
  const auto give_up = Clock::now() + std::chrono::seconds(10);
  for (bool any = true; any && Clock::now() < give_up;) {
    any = false;
    for (pid_t p : pids) any |= kill(p, 0) == 0;
    if (any) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::set<std::string> created;
  for (const auto& n : fastdds_shm_files()) {
    if (shm_before.count(n) == 0) created.insert(n);
  }
  remove_run_shm(created, domain, pids);
  _exit(0);
}

void tell(int fd, const std::string& line) {
  const std::string l = line + "\n";
  if (fd >= 0 && write(fd, l.data(), l.size()) < 0) {
    // The janitor is gone: nothing to tell.
  }
}

bool running(const std::vector<Child>& children, const std::string& name) {
  for (const auto& c : children) {
    if (c.name == name) return c.running;
  }
  return false;
}

// DDS Security (dds.security_dir): every service's credentials readable before any starts, and
// the directory made absolute in the configuration the services read, so that it means the same
// whatever their working directory. "" if fine (or no security), else what is wrong.
std::string check_credentials(SystemParams& p, config::Config& merged) {
  if (p.dds_security_dir.empty()) return "";
  char buf[PATH_MAX];
  if (realpath(p.dds_security_dir.c_str(), buf) != nullptr) p.dds_security_dir = buf;
  merged.mutable_dds()->set_security_dir(p.dds_security_dir);
  for (const char* name : dds::service::kAll) {
    const std::string why = dds::check_security({p.dds_security_dir, name});
    if (!why.empty()) return why;
  }
  return "";
}

}  // namespace

int run_system(const RunFlags& f) {
  // The configuration, validated before anything starts.
  ConfigFlags cf = f.config;
  if (cf.mode.empty()) cf.mode = "lockstep";
  SystemParams p;
  config::Config merged;
  try {
    p = load_config(cf, &merged);
  } catch (const ConfigError& e) {
    std::string what = e.what();
    if (!what.empty() && what.back() == '\n') what.pop_back();
    std::cerr << "rfdi run: " << what << "\n";
    return 2;
  }
  // The outputs too: a report that cannot be written must not wait for the whole run to say so.
  const std::string bad_output = check_output_paths(f.report, f.trace, f.record);
  if (!bad_output.empty()) {
    std::cerr << "rfdi run: " << bad_output << "\n";
    return 2;
  }
  if (const std::string why = check_credentials(p, merged); !why.empty()) {
    std::cerr << "rfdi run: " << why << "\n";
    return 2;
  }
  const std::string bin = f.bin_dir.empty() ? self_dir() : f.bin_dir;
  for (const char* name : dds::service::kAll) {
    if (!file_exists(bin + "/rfdi-" + name)) {
      std::cerr << "rfdi run: " << bin << "/rfdi-" << name << " not found (build every target)\n";
      return 2;
    }
  }
  std::string dir = f.run_dir;
  if (dir.empty()) {
    char tmpl[] = "/tmp/rfdi-run-XXXXXX";
    if (mkdtemp(tmpl) == nullptr) {
      std::cerr << "rfdi run: cannot create a run directory: " << std::strerror(errno) << "\n";
      return 1;
    }
    dir = tmpl;
  } else if (mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    std::cerr << "rfdi run: cannot create " << dir << ": " << std::strerror(errno) << "\n";
    return 1;
  }
  const std::string config_path = dir + "/config.pbtxt";
  {
    std::string text;
    google::protobuf::TextFormat::PrintToString(merged, &text);
    std::ofstream out(config_path);
    out << "# The layered configuration of this run, written by rfdi run.\n" << text;
    if (!out) {
      std::cerr << "rfdi run: cannot write " << config_path << "\n";
      return 1;
    }
  }

  std::string why;
  const int lock_fd = lock_domain(p.dds_domain, why);
  if (lock_fd < 0) {
    std::cerr << "rfdi run: " << why << "\n";
    return 2;
  }

  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGCHLD);
  sigprocmask(SIG_BLOCK, &set, nullptr);

  const std::set<std::string> shm_before = fastdds_shm_files();
  int janitor_fd = -1;
  const pid_t janitor = start_janitor(janitor_fd, shm_before, p.dds_domain);
  std::vector<Child> children;
  std::ofstream service_list(dir + "/services.txt");
  for (const char* name : dds::service::kAll) {
    std::vector<std::string> argv = {bin + "/rfdi-" + name, "--config", config_path,
                                     "--log-json", dir + "/" + name + ".log"};
    if (name == std::string(dds::service::kRecorder)) {
      if (!f.report.empty()) argv.insert(argv.end(), {"--report", f.report});
      if (!f.trace.empty()) argv.insert(argv.end(), {"--trace", f.trace});
      if (!f.record.empty()) argv.insert(argv.end(), {"--record", f.record});
    }
    Child c;
    c.name = name;
    c.pid = spawn(argv, set, name, p.mode == RunMode::kRealtime);
    c.running = c.pid > 0;
    tell(janitor_fd, std::to_string(c.pid));
    children.push_back(c);
    service_list << name << " " << c.pid << "\n";
  }
  service_list.close();
  std::cerr << "rfdi run: " << p.scenario << ", " << run_mode_name(p.mode) << ", domain " << p.dds_domain
            << ", " << p.steps << " steps; logs in " << dir << "\n";

  int status = 0;
  std::string failure;
  const auto t0 = Clock::now();
  bool done = false;
  while (!done) {
    timespec ts{0, 100000000};
    siginfo_t info{};
    const int sig = sigtimedwait(&set, &info, &ts);
    if (sig == SIGINT || sig == SIGTERM) {
      failure = std::string("interrupted (") + (sig == SIGINT ? "SIGINT" : "SIGTERM") + ")";
      status = 1;
      break;
    }
    for (Child* c : reap(children)) {
      if (c->name == dds::service::kRecorder && WIFEXITED(c->status) && WEXITSTATUS(c->status) == 0) {
        done = true;
        continue;
      }
      failure = describe(*c);
      status = 1;
      done = true;
      break;
    }
  }
  // A service died: the survivors react first (the alert, the safe stop: --linger seconds), then
  // the plant is told to end its run, and the recorder, which writes the report once it has the
  // plant's last step, gets up to 10 s to do so before everything is stopped.
  if (!failure.empty() && failure.rfind("interrupted", 0) != 0 && running(children, dds::service::kRecorder)) {
    std::cerr << "rfdi run: " << failure << "\n";
    const auto wait_until = [&](Clock::time_point until, const char* name) {
      while (Clock::now() < until && (name == nullptr || running(children, name))) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        for (Child* other : reap(children)) {
          if (other->name != dds::service::kRecorder || !WIFEXITED(other->status) ||
              WEXITSTATUS(other->status) != 0) {
            std::cerr << "rfdi run: " << describe(*other) << "\n";
          }
        }
      }
    };
    wait_until(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(f.linger_s)),
               nullptr);
    for (auto& c : children) {
      if (c.name == dds::service::kPlant && c.running) kill(c.pid, SIGTERM);
    }
    wait_until(Clock::now() + std::chrono::seconds(10), dds::service::kRecorder);
  }
  if (!failure.empty()) std::cerr << "rfdi run: " << failure << "; stopping the other services\n";
  stop_all(children);
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();

  std::set<std::string> created;
  for (const auto& n : fastdds_shm_files()) {
    if (shm_before.count(n) == 0) created.insert(n);
  }
  std::set<pid_t> pids;
  for (const auto& c : children) pids.insert(c.pid);
  const auto left = remove_run_shm(created, p.dds_domain, pids);
  if (!left.empty()) {
    std::cerr << "rfdi run: " << left.size() << " shared-memory file(s) still in use by another process\n";
  }
  tell(janitor_fd, "done");
  close(janitor_fd);
  if (janitor > 0) waitpid(janitor, nullptr, 0);
  close(lock_fd);
  std::cerr << "rfdi run: CPU time (s):";
  for (const auto& c : children) std::fprintf(stderr, " %s %.2f", c.name.c_str(), c.cpu_s);
  std::cerr << "\n";
  std::cerr << "rfdi run: peak RSS (MiB):";
  for (const auto& c : children) std::fprintf(stderr, " %s %.1f", c.name.c_str(), c.peak_rss_kib / 1024.0);
  std::cerr << "\n";
  if (status == 0) {
    std::cerr << "rfdi run: done in " << wall << " s";
    if (!f.report.empty()) std::cerr << "; report " << f.report;
    if (!f.record.empty()) std::cerr << "; recording " << f.record;
    std::cerr << "\n";
  } else {
    std::cerr << "rfdi run: failed: " << failure << "\n";
  }
  return status;
}

}  // namespace rfdi
