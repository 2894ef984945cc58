#include "common/report/report.h"

#include <fcntl.h>
#include <limits.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace rfdi {
namespace {

Json joint_id(int j) { return j < 0 ? Json(nullptr) : Json(j + 1); }

Json fault_params(const FaultSpec& f) {
  Json p = Json::object();
  if (f.type == FaultType::kRamp) p["slope_nm_per_s"] = f.slope;
  if (f.type == FaultType::kSaturated) p["tau_max_nm"] = f.tau_max;
  return p;
}

}  // namespace

Json make_report(const SystemParams& p, const std::string& mode, int64_t steps,
                 const Evaluator& eval, const SupervisorRecord& sup, IdentifierMethod method,
                 const Timing& timing) {
  Json r;
  r["report_version"] = 1;
  r["scenario"] = p.scenario;
  r["mode"] = mode;
  r["seed"] = p.seed;
  r["dt_s"] = p.dt;
  r["duration_s"] = p.duration_s;
  r["steps"] = steps;

  Json faults = Json::array();
  for (const auto& f : eval.faults()) {
    faults.push_back({{"joint", f.joint + 1},
                      {"type", fault_type_name(f.type)},
                      {"onset_s", f.onset_s},
                      {"params", fault_params(f)}});
  }
  r["faults"] = faults;

  Json det = Json::array(), fa = Json::array();
  for (const auto& d : eval.detections()) {
    if (d.false_alarm) {
      fa.push_back({{"joint", d.joint + 1}, {"t_s", d.t}});
    } else {
      det.push_back({{"joint", d.joint + 1}, {"t_s", d.t}, {"delay_ms", d.delay_ms}});
    }
  }
  r["detections"] = det;
  r["false_alarms"] = fa;

  Json ident = Json::array();
  for (const auto& w : eval.identification()) {
    Json e = {{"joint", w.joint + 1},
              {"method", identifier_method_name(method)},
              {"window_s", {w.from, w.to}}};
    if (w.samples > 0) {
      const double err = std::sqrt(w.sum_err2 / w.samples);
      const double fault = std::sqrt(w.sum_fault2 / w.samples);
      e["rms_error_nm"] = err;
      e["rms_fault_nm"] = fault;
      e["relative_rms_error"] = fault > 0 ? Json(err / fault) : Json(nullptr);
    } else {
      e["rms_error_nm"] = e["rms_fault_nm"] = e["relative_rms_error"] = nullptr;
    }
    e["samples"] = w.samples;
    ident.push_back(e);
  }
  r["identification"] = ident;

  Json diag = Json::array();
  for (const auto& d : sup.diagnoses) {
    Json params = Json::object();
    if (d.cls == FaultClass::kRamp) {
      params["slope_nm_per_s"] = d.fit.slope;
      params["ramp_start_s"] = d.fit.ramp_start;
    }
    if (d.cls == FaultClass::kSaturated) params["tau_max_nm"] = d.fit.tau_max;
    Json candidates = Json::object();
    for (FaultClass c : {FaultClass::kFreeSwinging, FaultClass::kLocked, FaultClass::kRamp,
                         FaultClass::kSaturated, FaultClass::kUnknown}) {
      const double pc = d.fit.candidates[static_cast<int>(c)];
      if (pc >= p.supervisor.candidate_min_probability) candidates[fault_class_name(c)] = pc;
    }
    diag.push_back({{"joint", d.joint + 1},
                    {"class", fault_class_name(d.cls)},
                    {"t_s", d.t},
                    {"confidence", d.fit.confidence},
                    {"params", params},
                    {"window_s", d.fit.window_s},
                    {"evidence",
                     {{"rms_free_nm", d.fit.rms_free},
                      {"rms_ramp_nm", d.fit.rms_ramp},
                      {"rms_saturated_nm", d.fit.rms_saturated},
                      {"tolerance_nm", d.fit.tolerance},
                      {"ramp_t_stat", d.fit.t_stat},
                      {"n_eff", d.fit.n_eff},
                      {"travel_rad", d.fit.travel},
                      {"creep_rad", d.fit.creep}}},
                    {"candidates", candidates},
                    {"committed", d.committed()}});
  }
  r["diagnoses"] = diag;

  Json resp = Json::array();
  for (const auto& x : sup.responses) {
    Json e = {{"joint", joint_id(x.joint)},
              {"action", action_name(x.action)},
              {"t_s", x.t},
              {"applied", x.applied},
              {"effective_step", x.apply_step}};
    if (x.action == Action::kDerate) e["time_scale"] = x.time_scale;
    e["provisional"] = x.provisional;
    resp.push_back(e);
  }
  r["responses"] = resp;

  Json alerts = Json::array();
  for (const auto& a : sup.alerts) {
    alerts.push_back({{"id", a.id},
                      {"severity", severity_name(a.severity)},
                      {"joint", joint_id(a.joint)},
                      {"t_s", a.t},
                      {"text", a.text},
                      {"class", fault_class_name(a.cls)},
                      {"response", action_name(a.response)},
                      {"acknowledged", a.acknowledged}});
  }
  r["alerts"] = alerts;

  Json track = Json::array();
  const Vec rms = eval.tracking_rms();
  for (int i = 0; i < rms.size(); ++i) track.push_back(rms[i]);
  r["tracking_rms_error_rad"] = track;

  Json outcomes = Json::array();
  for (const auto& o : eval.outcomes()) {
    const Response& x = sup.responses[o.response_index];
    Json e = {{"action", action_name(x.action)},
              {"joint", joint_id(x.joint)},
              {"effective_t_s", o.t_apply},
              {"window_s", {o.t_apply, o.end}}};
    if (o.stops) e["time_to_rest_s"] = o.time_to_rest >= 0 ? Json(o.time_to_rest) : Json(nullptr);
    Json healthy = Json::array();
    for (int i = 0; i < rms.size(); ++i) {
      if (!o.healthy[i] || o.healthy_samples[i] == 0) continue;
      healthy.push_back(
          {{"joint", i + 1},
           {"tracking_rms_error_rad", std::sqrt(o.sum_track2[i] / o.healthy_samples[i])}});
    }
    e["healthy_joints"] = healthy;
    outcomes.push_back(e);
  }
  r["response_outcomes"] = outcomes;

  r["timing"] = {{"wall_s", timing.wall_s},
                 {"realtime_factor",
                  timing.wall_s > 0 ? Json(timing.simulated_s / timing.wall_s) : Json(nullptr)}};
  if (timing.extra.is_object()) {
    for (const auto& [key, value] : timing.extra.items()) r["timing"][key] = value;
  }
  return r;
}

// Output files (output.h).
namespace {

// `path` through its symlinks, as the kernel follows them (at most 40): where its data lands. A
// link's relative target is taken from the link's directory. Stops at what is not a link (or
// does not exist: a dangling link names the file it will create).
std::string follow_links(const std::string& path) {
  std::string p = path;
  for (int hops = 0; hops <= 40; ++hops) {
    struct stat st {};
    if (lstat(p.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return p;
    std::string to(PATH_MAX, '\0');
    const ssize_t n = readlink(p.c_str(), to.data(), to.size());
    if (n <= 0) return p;
    to.resize(static_cast<size_t>(n));
    if (to[0] != '/') {
      const auto slash = p.rfind('/');
      to = (slash == std::string::npos ? std::string() : p.substr(0, slash + 1)) + to;
    }
    p = to;
  }
  throw std::runtime_error(path + ": too many levels of symbolic links");
}

std::string dir_of(const std::string& path) {
  const auto slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// Why `path` cannot be written, or "".
std::string output_problem(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) return "is a directory";
    if (S_ISSOCK(st.st_mode)) return "is a socket";
    if (!S_ISREG(st.st_mode)) {
      return access(path.c_str(), W_OK) == 0 ? "" : std::string("cannot write: ") + std::strerror(errno);
    }
  } else if (errno != ENOENT) {
    return std::strerror(errno);
  }
  // A regular file, or none yet: a temporary file is made beside it and renamed.
  std::string target;
  try {
    target = follow_links(path);
  } catch (const std::exception&) {
    return "too many levels of symbolic links";
  }
  const std::string dir = dir_of(target);
  struct stat ds {};
  if (stat(dir.c_str(), &ds) != 0) return "no directory " + dir + ": " + std::strerror(errno);
  if (!S_ISDIR(ds.st_mode)) return dir + " is not a directory";
  if (access(dir.c_str(), W_OK | X_OK) != 0) {
    return "cannot create a file in " + dir + ": " + std::strerror(errno);
  }
  return "";
}

// What names the same file: device and inode if it exists, else its absolute path.
std::string identity(const std::string& path, bool* char_device) {
  struct stat st {};
  *char_device = false;
  if (stat(path.c_str(), &st) == 0) {
    *char_device = S_ISCHR(st.st_mode);
    return std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  }
  const std::string target = follow_links(path);
  char buf[PATH_MAX];
  const std::string dir = realpath(dir_of(target).c_str(), buf) != nullptr ? buf : dir_of(target);
  return dir + "/" + target.substr(target.rfind('/') == std::string::npos ? 0 : target.rfind('/') + 1);
}

}  // namespace

std::string check_output_paths(const std::string& report, const std::string& trace) {
  return check_output_paths(report, trace, "");
}

std::string check_output_paths(const std::string& report, const std::string& trace,
                               const std::string& recording) {
  const std::pair<const char*, std::string> outputs[] = {
      {"report", report}, {"trace", trace}, {"recording", recording}};
  for (const auto& [what, path] : outputs) {
    if (path.empty()) continue;
    const std::string why = output_problem(path);
    if (!why.empty()) return std::string(what) + " " + path + ": " + why;
  }
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = i + 1; j < 3; ++j) {
      const auto& [a, pa] = outputs[i];
      const auto& [b, pb] = outputs[j];
      if (pa.empty() || pb.empty()) continue;
      bool dev = false, dev2 = false;
      if (identity(pa, &dev) == identity(pb, &dev2) && !(dev && dev2)) {
        return std::string(a) + " " + pa + " and " + b + " " + pb + " are the same file: one " +
               "would replace the other";
      }
    }
  }
  return "";
}

OutputFile::OutputFile(std::string path) : path_(std::move(path)) {
  if (path_.empty()) throw std::runtime_error("an output needs a file name");
  struct stat st {};
  const bool exists = stat(path_.c_str(), &st) == 0;
  if (exists && S_ISDIR(st.st_mode)) throw std::runtime_error(path_ + ": is a directory");
  if (exists && S_ISSOCK(st.st_mode)) throw std::runtime_error(path_ + ": is a socket");
  if (exists && !S_ISREG(st.st_mode)) {
    // A device or a fifo: written through, never replaced.
    const int fd = open(path_.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
    if (fd < 0 || (f_ = fdopen(fd, "wb")) == nullptr) {
      if (fd >= 0) close(fd);
      throw std::runtime_error(path_ + ": cannot write: " + std::strerror(errno));
    }
    target_ = path_;
    return;
  }
  target_ = follow_links(path_);
  const mode_t mode = exists ? (st.st_mode & 07777) : 0666;
  for (int attempt = 0; attempt < 100; ++attempt) {
    tmp_ = target_ + ".tmp." + std::to_string(getpid()) + "." + std::to_string(attempt);
    const int fd = open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno == EEXIST) continue;
    if (fd < 0) {
      tmp_.clear();
      throw std::runtime_error(path_ + ": cannot write: " + std::strerror(errno));
    }
    // An existing file keeps its mode; a new one gets 0666 less the umask (open applied it).
    if (exists) (void)fchmod(fd, mode);
    f_ = fdopen(fd, "wb");
    if (f_ == nullptr) {
      close(fd);
      unlink(tmp_.c_str());
      tmp_.clear();
      throw std::runtime_error(path_ + ": cannot write: " + std::strerror(errno));
    }
    return;
  }
  tmp_.clear();
  throw std::runtime_error(path_ + ": cannot make a temporary file beside it");
}

OutputFile::~OutputFile() {
  if (f_ != nullptr) std::fclose(f_);
  if (!tmp_.empty()) unlink(tmp_.c_str());
}

void OutputFile::commit() {
  if (f_ == nullptr) throw std::runtime_error(path_ + ": already written");
  bool ok = std::fflush(f_) == 0 && !std::ferror(f_);
  int err = errno;
  if (ok && !tmp_.empty() && fsync(fileno(f_)) != 0) ok = false, err = errno;
  if (std::fclose(f_) != 0 && ok) ok = false, err = errno;
  f_ = nullptr;
  if (!ok) throw std::runtime_error(path_ + ": write failed: " + std::strerror(err));
  if (tmp_.empty()) return;
  if (std::rename(tmp_.c_str(), target_.c_str()) != 0) {
    err = errno;
    throw std::runtime_error(path_ + ": cannot rename into place: " + std::strerror(err));
  }
  tmp_.clear();
}

void write_file_atomically(const std::string& path, const std::string& text) {
  OutputFile out(path);
  if (std::fwrite(text.data(), 1, text.size(), out.stream()) != text.size()) {
    throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
  }
  out.commit();
}

}  // namespace rfdi
