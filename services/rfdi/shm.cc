#include "services/rfdi/shm.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdlib>

namespace rfdi {
namespace {

const std::string kDir = "/dev/shm/";

bool starts_with(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }
bool ends_with(const std::string& s, const std::string& x) {
  return s.size() >= x.size() && s.compare(s.size() - x.size(), x.size(), x) == 0;
}
bool exists(const std::string& name) { return access((kDir + name).c_str(), F_OK) == 0; }
void remove(const std::string& name) { ::unlink((kDir + name).c_str()); }

// True if someone holds the lock file (shared or exclusive).
bool locked(const std::string& name) {
  const int fd = ::open((kDir + name).c_str(), O_RDWR | O_APPEND);
  if (fd < 0) return false;
  const bool busy = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
  ::close(fd);
  return busy;
}

// A segment or port "stem" is in use if one of its lock files is held.
bool in_use(const std::string& stem) {
  for (const char* suffix : {"_el", "_sl"}) {
    if (exists(stem + suffix) && locked(stem + suffix)) return true;
  }
  return false;
}

void remove_stem(const std::string& stem) {
  remove(stem);
  remove(stem + "_el");
  remove(stem + "_sl");
  if (starts_with(stem, "fastrtps_port")) remove("sem." + stem + "_mutex");
}

// The pid in a data-sharing file's writer GUID prefix, or -1.
long datasharing_pid(const std::string& name) {
  // fast_datasharing_01.0f.HH.HH.P0.P1.xx.xx.00.00.00.00_...
  const std::string prefix = "fast_datasharing_";
  const std::string g = name.substr(prefix.size());
  if (g.size() < 17) return -1;
  const long lo = std::strtol(g.substr(12, 2).c_str(), nullptr, 16);
  const long hi = std::strtol(g.substr(15, 2).c_str(), nullptr, 16);
  return lo | (hi << 8);
}

}  // namespace

std::set<std::string> fastdds_shm_files() {
  std::set<std::string> out;
  DIR* d = ::opendir(kDir.c_str());
  if (d == nullptr) return out;
  while (dirent* e = ::readdir(d)) {
    const std::string n = e->d_name;
    if (starts_with(n, "fastrtps_") || starts_with(n, "sem.fastrtps_") ||
        starts_with(n, "fast_datasharing_")) {
      out.insert(n);
    }
  }
  ::closedir(d);
  return out;
}

std::set<std::string> remove_run_shm(const std::set<std::string>& created, int domain,
                                     const std::set<pid_t>& pids) {
  const long port_lo = 7400 + 250L * domain, port_hi = port_lo + 249;
  for (const auto& n : created) {
    if (starts_with(n, "fast_datasharing_")) {
      const long pid = datasharing_pid(n);
      for (pid_t p : pids) {
        if ((p & 0xffff) == pid) remove(n);
      }
      continue;
    }
    std::string stem = n;
    if (starts_with(stem, "sem.")) stem = stem.substr(4, stem.size() - 4 - 6);  // _mutex
    if (ends_with(stem, "_el") || ends_with(stem, "_sl")) stem = stem.substr(0, stem.size() - 3);
    if (!starts_with(stem, "fastrtps_")) continue;
    if (in_use(stem)) continue;
    const bool has_lock = exists(stem + "_el") || exists(stem + "_sl");
    if (starts_with(stem, "fastrtps_port")) {
      const long port = std::strtol(stem.c_str() + 13, nullptr, 10);
      // A port with no lock file is one nobody listens on; only ports of this run's domain.
      if (!has_lock && (port < port_lo || port > port_hi)) continue;
    }
    remove_stem(stem);
  }
  std::set<std::string> left;
  for (const auto& n : created) {
    if (exists(n)) left.insert(n);
  }
  return left;
}

}  // namespace rfdi
