#include "services/rfdi/figures.h"

#include <dirent.h>
#include <fcntl.h>
#include <stdio.h>  // renameat2
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "common/dds/translate.h"
#include "common/record/mcap_reader.h"
#include "common/record/recording.h"
#include "services/rfdi/replay.h"

namespace rfdi {
namespace {

using Json = nlohmann::ordered_json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kMarker = ".rfdi-figures";

// Bad input: exit 2. Any other exception is a run-time failure: exit 1.
class BadInput : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// --- the report ---------------------------------------------------------------------------------

bool is_joint(const Json& j, int n, bool arm_ok) {
  if (arm_ok && j.is_null()) return true;
  return j.is_number_integer() && j.get<int64_t>() >= 1 && j.get<int64_t>() <= n;
}

// Throws BadInput naming what of the report schema (common/report/report.h) `r` lacks: what the
// figures and index.html read must be there with its type.
void check_report(const Json& r) {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw BadInput("not an rfdi report: " + what);
  };
  need(r.is_object(), std::string("expected a JSON object, got ") + r.type_name());
  need(r.value("report_version", Json()) == 1, "no \"report_version\": 1");
  for (const char* key : {"scenario", "mode"}) {
    need(r.contains(key) && r[key].is_string(), std::string("no \"") + key + "\" string");
  }
  for (const char* key : {"dt_s", "duration_s"}) {
    need(r.contains(key) && r[key].is_number() && r[key].get<double>() > 0,
         std::string("no positive \"") + key + "\"");
  }
  need(r.contains("steps") && r["steps"].is_number_integer() && r["steps"].get<int64_t>() >= 0,
       "no \"steps\" count");
  for (const char* key : {"faults", "detections", "false_alarms", "identification", "diagnoses",
                          "responses", "alerts", "tracking_rms_error_rad"}) {
    need(r.contains(key) && r[key].is_array(), std::string("no \"") + key + "\" list");
  }
  const size_t n = r["tracking_rms_error_rad"].size();
  need(n >= 1 && n <= msg::MAX_JOINTS, "\"tracking_rms_error_rad\" holds no value per joint");
  const int joints = static_cast<int>(n);
  auto each = [&](const char* list, bool arm_ok, std::initializer_list<const char*> numbers,
                  std::initializer_list<const char*> strings) {
    for (const auto& e : r[list]) {
      need(e.is_object() && e.contains("joint") && is_joint(e["joint"], joints, arm_ok),
           std::string("an entry of \"") + list + "\" without a joint in 1.." +
               std::to_string(joints));
      for (const char* key : numbers) {
        need(e.contains(key) && e[key].is_number(),
             std::string("an entry of \"") + list + "\" without a number \"" + key + "\"");
      }
      for (const char* key : strings) {
        need(e.contains(key) && e[key].is_string(),
             std::string("an entry of \"") + list + "\" without a string \"" + key + "\"");
      }
    }
  };
  each("faults", false, {"onset_s"}, {"type"});
  each("detections", false, {"t_s", "delay_ms"}, {});
  each("false_alarms", false, {"t_s"}, {});
  each("identification", false, {}, {});
  each("diagnoses", false, {"t_s"}, {"class"});
  each("responses", true, {"t_s"}, {"action"});
  each("alerts", true, {"t_s", "id"}, {"severity"});
}

int joints_of(const Json& report) {
  return static_cast<int>(report["tracking_rms_error_rad"].size());
}

// --- the recording ------------------------------------------------------------------------------

// One quantity of every joint at every step k in [0, steps); NaN where no sample gave it.
class PerStep {
 public:
  PerStep() = default;
  PerStep(int64_t steps, int n) : n_(n), v_(static_cast<size_t>(steps) * n, kNaN) {}
  double& at(int64_t k, int i) { return v_[static_cast<size_t>(k) * n_ + i]; }
  [[nodiscard]] double at(int64_t k, int i) const { return v_[static_cast<size_t>(k) * n_ + i]; }

 private:
  int n_ = 0;
  std::vector<double> v_;
};

struct DetectionSample {
  int joint;  // 1..n
  int64_t k;
  double t, dead_zone, mu;
};

// What a recording holds, by step k (0..steps-1). The flags say which steps each channel has a
// sample of; the signature's is 2 where the observer was running, 1 before.
struct Recorded {
  int n = 0;
  int64_t steps = 0;
  double dt = 0;
  Json report;
  std::string config_text;
  std::map<std::string, std::string> meta;  // the "rfdi" metadata record
  uint64_t messages = 0;
  std::vector<uint8_t> residual, truth, signature, state, torque;
  PerStep eps, dead_zone, mu, zeta_bar, zeta, zeta_hat, zeta_tau, q, q_ref;
  std::vector<DetectionSample> detections;
  // Samples left out: rejected by the checks the services apply (a rogue writer's, recorded as
  // they came), or a second sample of one step. The first reason.
  uint64_t skipped = 0;
  std::string skipped_why;
  // Where a recording cut off stops ("" if whole), and whether `report` is then a replay's (it
  // held none).
  std::string cut;
  bool report_replayed = false;
  size_t chunks = 0;  // whole chunks read

  void skip(record::Channel c, const std::string& why) {
    if (skipped++ == 0) skipped_why = std::string(record::spec(c).topic) + ": " + why;
  }
};

// Decodes one sample of M, checked by its translator; "" if taken, else why not.
template <typename M, typename Core, typename... Extra>
std::string checked(const mcap::MessageView& v, const dds::WireBounds& b, M& m, Core& core,
                    Extra&... extra) {
  if (!record::decode(v, m)) return "the bytes do not decode";
  return dds::from_msg(m, b, core, extra...);
}

// A step's first sample is kept; `seen` is the channel's flags.
bool first_of_step(Recorded& r, record::Channel c, std::vector<uint8_t>& seen, int64_t k,
                   uint8_t flag = 1) {
  if (seen[static_cast<size_t>(k)] != 0) {
    r.skip(c, "a second sample of step " + std::to_string(k));
    return false;
  }
  seen[static_cast<size_t>(k)] = flag;
  return true;
}

void take(const mcap::MessageView& v, Recorded& r) {
  using record::Channel;
  const dds::WireBounds b{r.n, r.steps};
  const auto c = static_cast<Channel>(v.channel);
  std::string why;
  switch (c) {
    case Channel::kResidual: {
      msg::Residual m;
      DetectorResult d;
      if (!(why = checked(v, b, m, d)).empty()) break;
      if (!first_of_step(r, c, r.residual, m.k())) return;
      for (int i = 0; i < r.n; ++i) {
        r.eps.at(m.k(), i) = d.eps[i];
        r.dead_zone.at(m.k(), i) = d.dead_zone[i];
        r.mu.at(m.k(), i) = m.mu()[i];  // checked: n finite values
      }
      return;
    }
    case Channel::kTruth: {
      msg::PlantTruth m;
      PlantTruth s;
      if (!(why = checked(v, b, m, s)).empty()) break;
      if (!first_of_step(r, c, r.truth, m.k())) return;
      for (int i = 0; i < r.n; ++i) {
        r.zeta_bar.at(m.k(), i) = s.zeta_bar[i];
        r.zeta.at(m.k(), i) = s.zeta[i];
      }
      return;
    }
    case Channel::kSignature: {
      msg::FaultSignature m;
      Signature s;
      IdentifierMethod method;
      if (!(why = checked(v, b, m, s, method)).empty()) break;
      if (!first_of_step(r, c, r.signature, m.k(), s.active ? 2 : 1) || !s.active) return;
      for (int i = 0; i < r.n; ++i) {
        r.zeta_hat.at(m.k(), i) = s.zeta_hat[i];
        r.zeta_tau.at(m.k(), i) = s.zeta_tau[i];
      }
      return;
    }
    case Channel::kState: {
      msg::JointState m;
      JointSample s;
      if (!(why = checked(v, b, m, s)).empty()) break;
      if (!first_of_step(r, c, r.state, m.k())) return;
      for (int i = 0; i < r.n; ++i) r.q.at(m.k(), i) = s.q[i];
      return;
    }
    case Channel::kTorque: {
      msg::TorqueCommand m;
      dds::TorqueStep s;
      if (!(why = checked(v, b, m, s)).empty()) break;
      if (!first_of_step(r, c, r.torque, m.k())) return;
      for (int i = 0; i < r.n; ++i) r.q_ref.at(m.k(), i) = s.q_ref[i];
      return;
    }
    case Channel::kDetection: {
      msg::FaultDetection m;
      dds::DetectionEvent e;
      if (!(why = checked(v, b, m, e)).empty()) break;
      for (const auto& d : r.detections) {
        if (d.joint == e.joint + 1 && d.k == e.k) return;  // the same event delivered again
      }
      r.detections.push_back({e.joint + 1, e.k, e.t, e.dead_zone, e.mu});
      return;
    }
    default:
      return;  // the events and health the figures take from the report, or not at all
  }
  r.skip(c, why);
}

const mcap::AttachmentInfo* attachment(const mcap::Scan& s, const std::string& name) {
  for (const auto& a : s.attachments) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

// Reads a whole rfdi recording: a first scan checks it and finds its report and run, a second
// decodes the samples. Throws BadInput naming what is wrong.
Recorded read_recording(const std::string& path) {
  Recorded r;
  mcap::Scan s;
  try {
    s = mcap::scan_file(path);
  } catch (const mcap::McapError& e) {
    throw BadInput(e.what());
  }
  if (!s.complete && s.chunks.empty()) {
    throw BadInput("the recording is cut off before its first whole chunk (" + s.stopped +
                   "): it holds no samples; `rfdi mcap-info` shows what it holds");
  }
  if (!s.problems.empty()) {
    throw BadInput("the recording is damaged: " + s.problems.front() +
                   (s.problems.size() > 1
                        ? " (and " + std::to_string(s.problems.size() - 1) + " more problems)"
                        : std::string()));
  }
  r.chunks = s.chunks.size();
  for (const record::Channel c :
       {record::Channel::kState, record::Channel::kTruth, record::Channel::kTorque,
        record::Channel::kResidual, record::Channel::kDetection, record::Channel::kSignature}) {
    if (record::find_channel(s, c) == nullptr) {
      throw BadInput(std::string("not an rfdi recording: no channel ") +
                     std::to_string(static_cast<int>(c)) + " " + record::spec(c).topic);
    }
  }
  const mcap::AttachmentInfo* report = attachment(s, "report.json");
  if (!s.complete) r.cut = "incomplete: read up to its chunk " + std::to_string(s.chunks.size()) + ", then " + s.stopped;
  if (!s.complete && report == nullptr) {
    // The recorder writes the report last: a recording cut off in its data has none. Its events
    // are those a replay with its own settings gives up to where it stops (what the live services
    // gave, for a lockstep run; the README's "Replay" says when a realtime run's may differ).
    // (Cut or damaged only in its summary, it holds its report, which is drawn.)
    r.report_replayed = true;
    try {
      r.report = replayed_report(path);
    } catch (const std::exception& e) {
      throw BadInput("the recording is " + r.cut + " and has no report; replaying it to make one failed: " +
                     e.what());
    }
  } else if (report == nullptr) {
    throw BadInput("the recording holds no report.json");
  } else {
    try {
      r.report = Json::parse(report->data);
    } catch (const Json::exception& e) {
      throw BadInput(std::string("its report.json is not JSON: ") + e.what());
    }
  }
  try {
    check_report(r.report);
  } catch (const BadInput& e) {
    throw BadInput(std::string(r.report_replayed ? "the replay's report: " : "its report.json: ") + e.what());
  }
  if (const auto* c = attachment(s, "config.pbtxt")) r.config_text = c->data;
  for (const auto& m : s.metadata) {
    if (m.name == "rfdi") r.meta = m.values;
  }
  r.n = joints_of(r.report);
  r.dt = r.report["dt_s"].get<double>();
  if (r.meta.count("joints") != 0 && r.meta["joints"] != std::to_string(r.n)) {
    throw BadInput("its metadata says " + r.meta["joints"] + " joints, its report " +
                   std::to_string(r.n));
  }
  // The run's planned length bounds the steps (the report counts those done).
  r.steps = r.report["steps"].get<int64_t>();
  if (r.meta.count("steps") != 0) {
    try {
      r.steps = std::max<int64_t>(r.steps, std::stoll(r.meta["steps"]));
    } catch (const std::exception&) {
      throw BadInput("its metadata's steps is not a number: " + r.meta["steps"]);
    }
  }
  // The series are held by step (9 values per joint and step): a bound on what a file may claim.
  if (r.steps > 10000000) {
    throw BadInput("a run of " + std::to_string(r.steps) + " steps: rfdi figures draws at most 10^7");
  }
  for (auto* seen : {&r.residual, &r.truth, &r.signature, &r.state, &r.torque}) {
    seen->assign(static_cast<size_t>(r.steps), 0);
  }
  for (auto* p : {&r.eps, &r.dead_zone, &r.mu, &r.zeta_bar, &r.zeta, &r.zeta_hat, &r.zeta_tau,
                  &r.q, &r.q_ref}) {
    *p = PerStep(r.steps, r.n);
  }
  try {
    s = mcap::scan_file(path, [&](const mcap::MessageView& v) { take(v, r); });
  } catch (const mcap::McapError& e) {
    throw BadInput(e.what());
  }
  // A recording still being written may have grown between the scans (and the replay).
  const bool cut = !r.cut.empty();
  if (s.complete == cut || s.chunks.size() != r.chunks) {
    throw BadInput("the recording changed while it was read" + (s.stopped.empty() ? "" : ": " + s.stopped));
  }
  r.messages = s.messages;
  return r;
}

// --- data files and scripts ---------------------------------------------------------------------

// The shortest text that reads back as the same double; "NaN" where there is none (gnuplot
// leaves a gap in a line there).
void put(std::string& s, double x) {
  if (!std::isfinite(x)) {
    s += "NaN";
    return;
  }
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, x);
  s.append(buf, res.ptr);
}

// A step's time, k * dt, to 10 significant digits (dt >= 1e-5 s: exact for runs under 10^5 s).
void put_time(std::string& s, int64_t k, double dt) {
  char buf[32];
  const int len = std::snprintf(buf, sizeof buf, "%.10g", static_cast<double>(k) * dt);
  s.append(buf, static_cast<size_t>(len));
  s += ' ';
  s += std::to_string(k);
}

std::string num(double x) {
  std::string s;
  put(s, x);
  return s;
}

// A label for gnuplot and index.html: what a scenario name may hold, no quote or markup.
std::string plain(const std::string& s) {
  std::string out;
  for (const char c : s) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) != 0 ||
                    std::strchr(" _.,:;=+-/()#", c) != nullptr;
    out += ok ? c : '?';
  }
  return out;
}

struct Figure {
  std::string name;     // NAME.dat/.gp/.png/.svg
  std::string data;     // the data file's name (figures may share one)
  std::string title;    // index.html
  std::string caption;  // index.html
};

// The colours of the series (matplotlib's defaults, readable on white).
constexpr const char* kBlue = "#1f77b4";
constexpr const char* kRed = "#d62728";
constexpr const char* kGrey = "#9a9a9a";
constexpr const char* kOrange = "#ff7f0e";

// The head of every script: what it draws, from which columns, and the loop that writes the PNG
// and the SVG of the same plot.
std::string script_begin(const std::string& name, const std::string& what,
                         const std::string& columns, int width, int height,
                         const std::string& page_title, bool enhanced, double t_end) {
  std::ostringstream o;
  o << "# rfdi figures: " << what << "\n"
    << "# Draws " << name << ".png and " << name << ".svg; run `gnuplot " << name
    << ".gp` in this directory to draw them again.\n"
    << "# Data: " << columns << "\n"
    << "set encoding utf8\n"
    << "do for [fmt in \"png svg\"] {\n"
    << "  if (fmt eq \"png\") {\n"
    << "    set terminal pngcairo size " << width << "," << height
    << " font \"DejaVu Sans,10\" " << (enhanced ? "enhanced" : "noenhanced") << "\n"
    << "  } else {\n"
    << "    set terminal svg size " << width << "," << height
    << " dynamic font \"DejaVu Sans,10\" " << (enhanced ? "enhanced" : "noenhanced") << "\n"
    << "  }\n"
    << "  set output \"" << name << ".\".fmt\n"
    << "  set grid\n"
    << "  set key outside right top vertical spacing 1.2\n"
    << "  set xlabel \"t [s]\"\n"
    << "  set xrange [0:" << num(t_end) << "]\n"
    << "  set offsets 0, 0, graph 0.05, graph 0.05\n"
    << "  set format y \"%g\"\n";
  if (!page_title.empty()) {
    o << "  set multiplot layout " << page_title << "\n";
  }
  return o.str();
}

std::string script_end(bool multiplot) {
  return std::string(multiplot ? "  unset multiplot\n" : "") + "  set output\n}\n";
}

std::string multiplot(int rows, const std::string& title) {
  return std::to_string(rows) + ",1 title \"" + plain(title) + "\" noenhanced";
}

// Dashed vertical lines at the true onsets (grey) and the detections (red) of joint j.
std::string onset_and_detection_lines(const Json& report, int j,
                                      const std::vector<DetectionSample>* detections) {
  std::ostringstream o;
  for (const auto& f : report["faults"]) {
    if (f["joint"] != j) continue;
    o << "  set arrow from " << num(f["onset_s"].get<double>()) << ", graph 0 to "
      << num(f["onset_s"].get<double>()) << ", graph 1 nohead dt 3 lw 1 lc rgb \"" << kGrey
      << "\"\n";
  }
  if (detections != nullptr) {
    for (const auto& d : *detections) {
      if (d.joint != j) continue;
      o << "  set arrow from " << num(d.t) << ", graph 0 to " << num(d.t)
        << ", graph 1 nohead dt 2 lw 1 lc rgb \"" << kRed << "\"\n";
    }
  }
  return o.str();
}

bool has_detection(const std::vector<DetectionSample>& detections, int j) {
  for (const auto& d : detections) {
    if (d.joint == j) return true;
  }
  return false;
}

// A panel with nothing to draw (no sample of its channel was recorded), saying so.
std::string empty_panel(const std::string& what) {
  return "  unset logscale y\n  set yrange [-1:1]\n  set label 1 \"" + what +
         "\" at graph 0.5, graph 0.5 center\n  plot NaN notitle\n  unset label 1\n";
}

// A joint's panel: its title, the y axis as a panel before may have left it.
std::string joint_title(int j) {
  return "  set title \"Joint " + std::to_string(j) + "\"\n  unset logscale y\n  set autoscale y\n";
}

// Figs. 2-4: D[eps] of seed eq. (28) with the prediction error |eps|, the threshold and the
// detection instants. residual.dat: t k, then per joint eps D[eps] mu; detections.dat: joint k t
// D[eps] mu of each detection event.
void residual_figure(const Recorded& r, const std::string& title,
                     std::map<std::string, std::string>& files) {
  std::string d = "# rfdi/detector/residual, every step recorded: t [s], k, then per joint i: "
                  "eps_i [N*m], D[eps_i] (seed eq. 28) [N*m], mu_i (threshold) [N*m]\n";
  int64_t rows = 0;
  for (int64_t k = 0; k < r.steps; ++k) {
    if (r.residual[static_cast<size_t>(k)] == 0) continue;
    ++rows;
    put_time(d, k, r.dt);
    for (int i = 0; i < r.n; ++i) {
      d += ' ';
      put(d, r.eps.at(k, i));
      d += ' ';
      put(d, r.dead_zone.at(k, i));
      d += ' ';
      put(d, r.mu.at(k, i));
    }
    d += '\n';
  }
  files["residual.dat"] = std::move(d);
  std::string det = "# rfdi/detector/detection, each event: joint, k, t [s], D[eps] [N*m], mu "
                    "[N*m]\n";
  for (const auto& e : r.detections) {
    det += std::to_string(e.joint) + " " + std::to_string(e.k) + " " + num(e.t) + " " +
           num(e.dead_zone) + " " + num(e.mu) + "\n";
  }
  files["detections.dat"] = std::move(det);

  std::ostringstream o;
  o << script_begin("residual",
                    "fault detection (the seed's Figs. 2-4): per joint the dead-zone residual "
                    "D[eps] (eq. 28), the prediction error |eps| (b), the threshold mu (a) and the "
                    "instants the faults are detected (c; red dashed; the true onsets grey)",
                    "residual.dat (t k, then per joint eps D mu), detections.dat (joint k t D mu)",
                    1100, 120 + 300 * r.n, multiplot(r.n, title + ": fault detection"), true, r.steps * r.dt)
    << "  set ylabel \"N·m\"\n";
  for (int j = 1; j <= r.n; ++j) {
    const int c = 3 + 3 * (j - 1);
    // From two decades under the threshold: the sensor noise's floor, not every tiny |eps|.
    double mu = kNaN;
    for (int64_t k = 0; k < r.steps && std::isnan(mu); ++k) {
      if (r.residual[static_cast<size_t>(k)] != 0) mu = r.mu.at(k, j - 1);
    }
    o << joint_title(j) << onset_and_detection_lines(r.report, j, &r.detections);
    if (rows == 0) {
      o << empty_panel("no residual recorded") << "  unset arrow\n";
      continue;
    }
    o << "  set logscale y\n";
    if (mu > 0) o << "  set yrange [" << num(mu / 100) << ":*]\n";
    o << "  plot \"residual.dat\" using 1:(abs($" << c << ")) with lines lw 1 lc rgb \"" << kGrey
      << "\" title \"|ε_" << j << "| prediction error (b)\", \\\n"
      << "       \"\" using 1:($" << c + 1 << " > 0 ? $" << c + 1
      << " : NaN) with lines lw 1.5 lc rgb \"" << kBlue << "\" title \"D[ε_" << j
      << "] (eq. 28)\", \\\n"
      << "       \"\" using 1:" << c + 2 << " with lines lw 2 dt 2 lc rgb \"" << kRed
      << "\" title \"threshold μ_" << j << " (a)\"";
    if (has_detection(r.detections, j)) {
      o << ", \\\n       \"detections.dat\" using 3:($1 == " << j
        << " ? $4 : NaN) with points pt 7 ps 1.3 lc rgb \"" << kRed << "\" title \"detected (c)\"";
    }
    o << "\n  unset arrow\n";
  }
  o << script_end(true);
  files["residual.gp"] = o.str();
}

// Figs. 5-7: zeta~ = zeta_bar - zeta^ (seed eq. 13) while the observer runs. ident_error.dat: t k,
// then per joint zeta~_i; a blank line where the observer was not running (a gap in the lines).
void ident_error_figure(const Recorded& r, const std::string& title,
                        std::map<std::string, std::string>& files) {
  std::string d = "# the identification error zeta~ = zeta_bar - zeta^ (seed eq. 13) of every "
                  "step with the truth and a running observer: t [s], k, then per joint "
                  "zeta~_i [rad/s^2]\n";
  int64_t last = -2;
  for (int64_t k = 0; k < r.steps; ++k) {
    const auto u = static_cast<size_t>(k);
    if (r.signature[u] != 2 || r.truth[u] == 0) continue;
    if (last >= 0 && k != last + 1) d += '\n';
    last = k;
    put_time(d, k, r.dt);
    for (int i = 0; i < r.n; ++i) {
      d += ' ';
      put(d, r.zeta_bar.at(k, i) - r.zeta_hat.at(k, i));
    }
    d += '\n';
  }
  const bool empty = last < 0;
  files["ident_error.dat"] = std::move(d);
  std::ostringstream o;
  o << script_begin("ident_error",
                    "the fault-identification error zeta~ = zeta_bar - zeta^ (the seed's Figs. "
                    "5-7, eq. 13) while the observer runs (from T_f, eq. 9)",
                    "ident_error.dat (t k, then per joint zeta~)", 1100, 120 + 300 * r.n,
                    multiplot(r.n, title + ": fault-identification error"), true, r.steps * r.dt)
    << "  set ylabel \"rad/s²\"\n";
  for (int j = 1; j <= r.n; ++j) {
    o << joint_title(j) << onset_and_detection_lines(r.report, j, &r.detections);
    if (empty) {
      o << empty_panel("the observer never ran");
    } else {
      o << "  plot \"ident_error.dat\" using 1:" << 2 + j << " with lines lw 1 lc rgb \"" << kBlue
        << "\" title \"ζ̃_" << j << " = ζ̄_" << j << " − ζ̂_" << j << "\", \\\n"
        << "       0 with lines lw 1 lc rgb \"black\" notitle\n";
    }
    o << "  unset arrow\n";
  }
  o << script_end(true);
  files["ident_error.gp"] = o.str();
}

// Figs. 8-10 (and the same in torque space): signature.dat: t k, then per joint zeta_bar zeta^
// zeta M(q)zeta^; zeta^ NaN where the observer was not running.
void signature_figures(const Recorded& r, const std::string& title,
                       std::map<std::string, std::string>& files) {
  int64_t rows = 0;
  std::string d = "# the fault signature of every step with the truth: t [s], k, then per joint i: "
                  "zeta_bar_i = (M^-1 zeta)_i (true) [rad/s^2], zeta^_i (seed eq. 14) [rad/s^2], "
                  "zeta_i (true fault torque) [N*m], (M(q) zeta^)_i [N*m]; NaN: the observer was "
                  "not running\n";
  for (int64_t k = 0; k < r.steps; ++k) {
    const auto u = static_cast<size_t>(k);
    if (r.truth[u] == 0) continue;
    ++rows;
    put_time(d, k, r.dt);
    const bool active = r.signature[u] == 2;
    for (int i = 0; i < r.n; ++i) {
      d += ' ';
      put(d, r.zeta_bar.at(k, i));
      d += ' ';
      put(d, active ? r.zeta_hat.at(k, i) : kNaN);
      d += ' ';
      put(d, r.zeta.at(k, i));
      d += ' ';
      put(d, active ? r.zeta_tau.at(k, i) : kNaN);
    }
    d += '\n';
  }
  files["signature.dat"] = std::move(d);
  const char* columns = "signature.dat (t k, then per joint zeta_bar zeta^ zeta M(q)zeta^)";
  struct Variant {
    const char* name;
    const char* what;
    const char* page;
    const char* unit;
    const char* truth;
    const char* estimate;
    int col;  // the truth's column for joint 1 (the estimate's follows)
  };
  for (const Variant& v :
       {Variant{"signature",
                "the fault signature zeta^ (the seed's Figs. 8-10, eq. 14) against the true "
                "zeta_bar = M^-1 zeta of rfdi/plant/truth",
                ": fault signature", "rad/s²", "ζ̄", "ζ̂", 3},
        Variant{"signature_nm",
                "the fault signature in torque space, M(q) zeta^, against the true fault torque "
                "zeta (what the report's identification error measures)",
                ": fault signature in torque space", "N·m", "ζ", "M(q)ζ̂", 5}}) {
    std::ostringstream o;
    o << script_begin(v.name, v.what, columns, 1100, 120 + 300 * r.n,
                      multiplot(r.n, title + v.page), true, r.steps * r.dt)
      << "  set ylabel \"" << v.unit << "\"\n";
    for (int j = 1; j <= r.n; ++j) {
      const int c = v.col + 4 * (j - 1);
      o << joint_title(j) << onset_and_detection_lines(r.report, j, &r.detections);
      if (rows == 0) {
        o << empty_panel("no plant truth recorded") << "  unset arrow\n";
        continue;
      }
      o << "  plot \"signature.dat\" using 1:" << c + 1 << " with lines lw 1 lc rgb \"" << kBlue
        << "\" title \"" << v.estimate << "_" << j << " identified\", \\\n"
        << "       \"\" using 1:" << c << " with lines lw 1.5 lc rgb \"" << kOrange << "\" title \""
        << v.truth << "_" << j << " true\"\n"
        << "  unset arrow\n";
    }
    o << script_end(true);
    files[std::string(v.name) + ".gp"] = o.str();
  }
}

// Joint tracking: tracking.dat: t k, then per joint q q_d; q_d NaN where no torque sample was
// recorded for the step.
void tracking_figure(const Recorded& r, const std::string& title,
                     std::map<std::string, std::string>& files) {
  int64_t rows = 0;
  std::string d = "# joint tracking, every step with a plant state: t [s], k, then per joint i: "
                  "q_i (measured) [rad], q_d_i (the reference the controller tracked, seed eq. "
                  "27) [rad]\n";
  for (int64_t k = 0; k < r.steps; ++k) {
    const auto u = static_cast<size_t>(k);
    if (r.state[u] == 0) continue;
    ++rows;
    put_time(d, k, r.dt);
    for (int i = 0; i < r.n; ++i) {
      d += ' ';
      put(d, r.q.at(k, i));
      d += ' ';
      put(d, r.torque[u] != 0 ? r.q_ref.at(k, i) : kNaN);
    }
    d += '\n';
  }
  files["tracking.dat"] = std::move(d);
  std::ostringstream o;
  o << script_begin("tracking", "joint tracking: the measured q against the reference q_d",
                    "tracking.dat (t k, then per joint q q_d)", 1100, 120 + 260 * r.n,
                    multiplot(r.n, title + ": joint tracking"), true, r.steps * r.dt)
    << "  set ylabel \"rad\"\n";
  for (int j = 1; j <= r.n; ++j) {
    const int c = 3 + 2 * (j - 1);
    o << joint_title(j) << onset_and_detection_lines(r.report, j, &r.detections);
    if (rows == 0) {
      o << empty_panel("no plant state recorded") << "  unset arrow\n";
      continue;
    }
    o << "  plot \"tracking.dat\" using 1:" << c + 1 << " with lines lw 2 lc rgb \"" << kGrey
      << "\" title \"q_{d" << j << "} reference\", \\\n"
      << "       \"\" using 1:" << c << " with lines lw 1 lc rgb \"" << kBlue << "\" title \"q_" << j
      << " measured\"\n"
      << "  unset arrow\n";
  }
  o << script_end(true);
  files["tracking.gp"] = o.str();
}

// The timeline, from the report: timeline.dat rows `kind joint t y "label"`, one per event (kinds
// 1..10), lane y = joint (0: the whole arm) with the kinds a little above or below it; then the
// labels (kind 11): the fault types, the diagnosed class where it changes and the responses,
// each a second line away from the one before it where they would overlap.
void timeline_figure(const Json& report, const std::string& title,
                     std::map<std::string, std::string>& files) {
  struct Kind {
    int id;
    const char* what;
    double dy;
    const char* style;
  };
  const Kind kinds[] = {
      {1, "fault onset (true)", 0.3, "pt 9 ps 1.6 lc rgb \"#555555\""},
      {2, "detection", 0.15, "pt 7 ps 1.2 lc rgb \"#d62728\""},
      {3, "false alarm", 0.15, "pt 3 ps 1.6 lc rgb \"#d62728\""},
      {4, "diagnosis (undetermined)", 0.0, "pt 6 ps 1.0 lc rgb \"#9467bd\""},
      {5, "diagnosis (committed)", 0.0, "pt 7 ps 1.0 lc rgb \"#9467bd\""},
      {6, "response applied", -0.12, "pt 5 ps 1.2 lc rgb \"#ff7f0e\""},
      {7, "response advisory", -0.12, "pt 4 ps 1.2 lc rgb \"#ff7f0e\""},
      {8, "alert info", -0.42, "pt 13 ps 1.2 lc rgb \"#2ca02c\""},
      {9, "alert warning", -0.42, "pt 13 ps 1.2 lc rgb \"#e6b800\""},
      {10, "alert critical", -0.42, "pt 13 ps 1.2 lc rgb \"#d62728\""},
  };
  constexpr int kLabel = 11;
  const int n = joints_of(report);
  const double duration = report["duration_s"].get<double>();
  const int width = 1100, height = 220 + 130 * (n + 1);
  // A label's width in seconds: 8-point characters of about 6 px on a plot about 740 px wide.
  const double s_per_char = 6.0 * duration / 740.0;
  std::set<int> used;
  std::string d = "# the run's events, from its report: kind, joint (0: the whole arm), t [s], y "
                  "(the joint's lane), label. Kinds: 1 fault onset (true), 2 detection, 3 false "
                  "alarm, 4 diagnosis undetermined, 5 diagnosis committed, 6 response applied, 7 "
                  "response advisory (not applied), 8 alert info, 9 alert warning, 10 alert "
                  "critical; 11 a label (the fault type, the class where it changes, the "
                  "response)\n";
  std::string labels;
  auto lane = [](const Json& joint) { return joint.is_null() ? 0 : joint.get<int>(); };
  auto row = [&](int kind, const Json& joint, double t) {
    const int j = lane(joint);
    used.insert(kind);
    d += std::to_string(kind) + " " + std::to_string(j) + " " + num(t) + " " +
         num(j + kinds[kind - 1].dy) + " \"\"\n";
  };
  // The end (s) of the last label on each line of each joint, to put the next one on the other.
  std::map<std::pair<int, double>, double> ends;
  auto label = [&](const Json& joint, double t, double dy, double dy2, const std::string& text) {
    const int j = lane(joint);
    const double y = ends[{j, dy}] > t && ends[{j, dy2}] <= t ? dy2 : dy;
    ends[{j, y}] = t + (static_cast<double>(text.size()) + 2) * s_per_char;
    used.insert(kLabel);
    labels += std::to_string(kLabel) + " " + std::to_string(j) + " " + num(t) + " " +
              num(j + y) + " \"" + plain(text) + "\"\n";
  };
  for (const auto& f : report["faults"]) {
    row(1, f["joint"], f["onset_s"].get<double>());
    label(f["joint"], f["onset_s"].get<double>(), 0.3, 0.3, f["type"].get<std::string>());
  }
  for (const auto& e : report["detections"]) row(2, e["joint"], e["t_s"].get<double>());
  for (const auto& e : report["false_alarms"]) row(3, e["joint"], e["t_s"].get<double>());
  std::map<int, std::string> last_class;  // a class is labelled where it changes
  for (const auto& e : report["diagnoses"]) {
    const std::string cls = e["class"].get<std::string>();
    const int j = e["joint"].get<int>();
    const bool committed = e.value("committed", Json(false)) == true;
    row(committed ? 5 : 4, e["joint"], e["t_s"].get<double>());
    if (last_class[j] != cls) label(e["joint"], e["t_s"].get<double>(), 0.075, 0.165, cls);
    last_class[j] = cls;
  }
  for (const auto& e : report["responses"]) {
    const bool applied = e.value("applied", Json(false)) == true;
    row(applied ? 6 : 7, e["joint"], e["t_s"].get<double>());
    label(e["joint"], e["t_s"].get<double>(), -0.21, -0.3, e["action"].get<std::string>());
  }
  for (const auto& e : report["alerts"]) {
    const std::string sev = e["severity"].get<std::string>();
    row(sev == "info" ? 8 : sev == "warning" ? 9 : 10, e["joint"], e["t_s"].get<double>());
  }
  files["timeline.dat"] = d + labels;

  std::ostringstream o;
  o << script_begin("timeline",
                    "the run's timeline from its report: per joint the true fault onsets, "
                    "detections, diagnoses, responses (accommodation) and alerts",
                    "timeline.dat (kind joint t y \"label\")", width, height, "", false, duration)
    << "  set title \"" << plain(title) << ": detection, diagnosis, response and alerts\"\n"
    << "  set yrange [-0.6:" << n + 0.6 << "]\n"
    << "  set offsets 0, 0, 0, 0\n"
    << "  set grid noytics\n"
    << "  set ytics (\"arm\" 0";
  for (int j = 1; j <= n; ++j) o << ", \"joint " << j << "\" " << j;
  o << ")\n";
  for (int j = 0; j <= n; ++j) {
    o << "  set arrow from graph 0, first " << j << " to graph 1, first " << j
      << " nohead lw 1 lc rgb \"#dddddd\" back\n";
  }
  if (used.empty()) {
    o << "  set label 1 \"no events\" at graph 0.5, graph 0.5 center\n  plot NaN notitle\n";
  } else {
    o << "  plot ";
    bool first = true;
    for (const Kind& k : kinds) {
      if (used.count(k.id) == 0) continue;
      o << (first ? "" : ", \\\n       ") << "\"timeline.dat\" using 3:($1 == " << k.id
        << " ? $4 : NaN) with points " << k.style << " title \"" << k.what << "\"";
      first = false;
    }
    if (used.count(kLabel) != 0) {
      o << ", \\\n       \"\" using 3:($1 == " << kLabel
        << " ? $4 : NaN):5 with labels left offset 0.8,0 font \",8\" notitle";
    }
    o << "\n";
  }
  o << "  unset label 1\n  unset arrow\n" << script_end(false);
  files["timeline.gp"] = o.str();
}

// --- index.html ---------------------------------------------------------------------------------

std::string html(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// A report value as a table cell: a number to 6 digits, exactly as the report prints it in its
// title; null as a dash.
std::string cell(const Json& v) {
  if (v.is_null()) return "<td>—</td>";
  if (v.is_boolean()) return std::string("<td>") + (v.get<bool>() ? "yes" : "no") + "</td>";
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
    return "<td class=\"n\" title=\"" + v.dump() + "\">" + buf + "</td>";
  }
  if (v.is_number()) return "<td class=\"n\">" + v.dump() + "</td>";
  if (v.is_string()) return "<td>" + html(v.get<std::string>()) + "</td>";
  if (v.is_array()) {
    std::string s = "<td>";
    for (size_t i = 0; i < v.size(); ++i) {
      const std::string c = cell(v[i]);  // <td ...>x</td> → its inner part, as a span
      s += (i ? " – " : "") + std::string("<span") + c.substr(3, c.size() - 8) + "</span>";
    }
    return s + "</td>";
  }
  // An object: key value pairs.
  std::string s = "<td>";
  bool first = true;
  for (const auto& [k, x] : v.items()) {
    const std::string c = cell(x);
    s += (first ? "" : ", ") + html(k) + " <span" + c.substr(3, c.size() - 8) + "</span>";
    first = false;
  }
  return s + "</td>";
}

// A table of a report list: one row per entry, one column per key (those of `keys` present).
std::string table(const Json& list, const std::vector<std::pair<std::string, std::string>>& keys) {
  if (list.empty()) return "<p class=\"none\">none</p>\n";
  std::string s = "<table>\n<tr>";
  for (const auto& [key, head] : keys) s += "<th>" + html(head) + "</th>";
  s += "</tr>\n";
  for (const auto& e : list) {
    s += "<tr>";
    for (const auto& [key, head] : keys) {
      s += e.contains(key) ? cell(e[key]) : "<td></td>";
    }
    s += "</tr>\n";
  }
  return s + "</table>\n";
}

const std::vector<Figure>& all_figures() {
  static const std::vector<Figure> figures = {
      {"residual", "residual.dat", "Fault detection (the seed's Figs. 2–4)",
       "Per joint the dead-zone residual D[ε] of eq. (28) (blue), the prediction error |ε| (b, "
       "grey), the threshold μ (a, red dashed) and the instants the faults are detected (c, red "
       "points and dashed lines); grey dashed lines: the true onsets. Logarithmic scale: "
       "D[ε] = 0 below the threshold is not drawn."},
      {"ident_error", "ident_error.dat", "Fault-identification error (Figs. 5–7)",
       "ζ̃ = ζ̄ − ζ̂ (eq. 13, rad/s²) while the observer runs (from the detection, eq. 9): it "
       "decreases toward zero as the fault is identified."},
      {"signature", "signature.dat", "Fault signature (Figs. 8–10)",
       "The identified ζ̂ (eq. 14, blue) against the true ζ̄ = M⁻¹ζ of rfdi/plant/truth (grey), "
       "rad/s²."},
      {"signature_nm", "signature.dat", "Fault signature in torque space",
       "M(q)ζ̂ (blue) against the true fault torque ζ (grey), N·m: the error the report's "
       "identification table measures (over its windows)."},
      {"tracking", "tracking.dat", "Joint tracking",
       "The measured q (blue) against the reference q_d the controller tracked (grey, eq. 27)."},
      {"timeline", "timeline.dat", "Timeline",
       "Per joint (and the whole arm): the true fault onsets, detections and false alarms, "
       "diagnoses (hollow: undetermined, filled: committed; the class where it changes), "
       "responses (filled: applied, hollow: advisory) and alerts by severity. From the report."},
  };
  return figures;
}

std::string index_html(const std::string& source, const Json& r, const Recorded* rec,
                       const std::vector<Figure>& drawn) {
  std::ostringstream o;
  const std::string scenario = r["scenario"].get<std::string>();
  o << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n"
    << "<title>rfdi figures: " << html(scenario) << "</title>\n"
    << "<style>\n"
    << "body { font-family: 'DejaVu Sans', sans-serif; margin: 1.5em; color: #222; }\n"
    << "table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 90%; }\n"
    << "th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; }\n"
    << "td.n { text-align: right; font-variant-numeric: tabular-nums; }\n"
    << "figure { margin: 1em 0 2em; } img { max-width: 100%; border: 1px solid #eee; }\n"
    << "p.none { color: #777; } .files a { margin-right: 0.8em; }\n"
    << "</style>\n</head>\n<body>\n"
    << "<h1>" << html(scenario) << "</h1>\n<p>From <code>" << html(source) << "</code>: "
    << (rec != nullptr ? "a recording" : "a report") << ". Mode " << html(r["mode"].get<std::string>())
    << ", seed " << html(r.value("seed", Json()).dump()) << ", dt " << html(r["dt_s"].dump()) << " s, duration "
    << html(r["duration_s"].dump()) << " s, " << html(r["steps"].dump()) << " steps";
  if (rec != nullptr) {
    o << "; " << rec->messages << " messages";
    for (const char* key : {"time_base", "rfdi_version", "rfdi_commit"}) {
      if (rec->meta.count(key) != 0) o << ", " << key << " " << html(rec->meta.at(key));
    }
    if (rec->skipped != 0) {
      o << "; " << rec->skipped << " samples left out (first: " << html(rec->skipped_why) << ")";
    }
  }
  if (rec != nullptr && !rec->cut.empty()) {
    o << ".</p>\n<p class=\"cut\"><strong>The recording is " << html(rec->cut) << ".</strong> "
      << (rec->report_replayed ? "It holds no report: the events and numbers here are those of a replay "
                                 "of it with its own settings (<code>rfdi replay</code>), up to where it stops"
                               : "Its report is whole: the events and numbers here are the run's");
  }
  o << ". <a href=\"report.json\">report.json</a>"
    << (rec != nullptr && !rec->config_text.empty() ? " · <a href=\"config.pbtxt\">config.pbtxt</a>"
                                                    : "")
    << "</p>\n";

  o << "<h2>Faults</h2>\n"
    << table(r["faults"], {{"joint", "joint"}, {"type", "type"}, {"onset_s", "onset [s]"},
                           {"params", "parameters"}})
    << "<h2>Detection</h2>\n"
    << table(r["detections"],
             {{"joint", "joint"}, {"t_s", "detected at [s]"}, {"delay_ms", "delay [ms]"}})
    << "<h3>False alarms</h3>\n"
    << table(r["false_alarms"], {{"joint", "joint"}, {"t_s", "at [s]"}})
    << "<h2>Identification</h2>\n"
    << table(r["identification"],
             {{"joint", "joint"}, {"method", "method"}, {"window_s", "window [s]"},
              {"rms_error_nm", "RMS error [N·m]"}, {"rms_fault_nm", "RMS fault [N·m]"},
              {"relative_rms_error", "relative error"}, {"samples", "samples"}})
    << "<h2>Diagnoses</h2>\n"
    << table(r["diagnoses"], {{"joint", "joint"}, {"class", "class"}, {"t_s", "t [s]"},
                              {"committed", "committed"}, {"confidence", "confidence"},
                              {"params", "parameters"}, {"candidates", "candidates"},
                              {"window_s", "window [s]"}})
    << "<h2>Responses</h2>\n"
    << table(r["responses"], {{"joint", "joint"}, {"action", "action"}, {"t_s", "t [s]"},
                              {"applied", "applied"}, {"effective_step", "effective step"},
                              {"provisional", "provisional"}, {"time_scale", "time scale"}})
    << "<h2>Alerts</h2>\n"
    << table(r["alerts"], {{"id", "id"}, {"severity", "severity"}, {"joint", "joint"},
                           {"t_s", "t [s]"}, {"class", "class"}, {"response", "response"},
                           {"acknowledged", "acknowledged"}, {"text", "text"}})
    << "<h2>Tracking</h2>\n<table>\n<tr><th>joint</th><th>RMS tracking error [rad]</th></tr>\n";
  for (size_t i = 0; i < r["tracking_rms_error_rad"].size(); ++i) {
    o << "<tr><td>" << i + 1 << "</td>" << cell(r["tracking_rms_error_rad"][i]) << "</tr>\n";
  }
  o << "</table>\n";
  if (r.contains("response_outcomes") && r["response_outcomes"].is_array()) {
    o << "<h3>What the responses achieved</h3>\n"
      << table(r["response_outcomes"],
               {{"action", "action"}, {"joint", "joint"}, {"effective_t_s", "effective [s]"},
                {"window_s", "window [s]"}, {"time_to_rest_s", "time to rest [s]"},
                {"healthy_joints", "healthy joints"}});
  }
  if (r.contains("timing") && r["timing"].is_object()) {
    o << "<h2>Timing</h2>\n<table>\n";
    for (const auto& [k, v] : r["timing"].items()) {
      o << "<tr><th>" << html(k) << "</th>" << cell(v) << "</tr>\n";
    }
    o << "</table>\n";
  }

  o << "<h2>Figures</h2>\n";
  for (const Figure& f : drawn) {
    o << "<figure id=\"" << f.name << "\">\n<h3>" << html(f.title) << "</h3>\n"
      << "<a href=\"" << f.name << ".svg\"><img src=\"" << f.name << ".png\" alt=\""
      << html(f.title) << "\"/></a>\n<figcaption>" << html(f.caption)
      << " <span class=\"files\"><a href=\"" << f.name << ".svg\">SVG</a><a href=\"" << f.name
      << ".png\">PNG</a><a href=\"" << f.data << "\">data</a><a href=\"" << f.name
      << ".gp\">gnuplot script</a></span></figcaption>\n</figure>\n";
  }
  if (rec == nullptr) {
    o << "<p class=\"none\">Not drawn from a report alone (they need a recording: <code>rfdi "
         "sim --record</code> or <code>rfdi run --record</code>, then <code>rfdi figures "
         "FILE.mcap</code>):";
    for (const Figure& f : all_figures()) {
      if (f.name != "timeline") o << " " << html(f.title) << ";";
    }
    o << "</p>\n";
  }
  o << "</body>\n</html>\n";
  return o.str();
}

// --- files, directories and gnuplot ---------------------------------------------------------------

std::string dir_of(const std::string& path) {
  const auto slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

void write_file(const std::string& path, const std::string& text) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const int err = errno;
  if (std::fclose(f) != 0 || !ok) {
    throw std::runtime_error(path + ": write failed: " + std::strerror(ok ? errno : err));
  }
}

// The names in a directory (not . and ..); throws if it cannot be read.
std::vector<std::string> entries(const std::string& dir) {
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) throw BadInput(dir + ": cannot read: " + std::strerror(errno));
  std::vector<std::string> names;
  while (const dirent* e = readdir(d)) {
    const std::string name = e->d_name;
    if (name != "." && name != "..") names.push_back(name);
  }
  closedir(d);
  return names;
}

// A directory this command made: its files (it holds no other kind) are removed with it unless
// it is kept.
class TempDir {
 public:
  explicit TempDir(std::string path) : path_(std::move(path)) {}
  ~TempDir() {
    if (path_.empty()) return;
    try {
      for (const auto& name : entries(path_)) unlink((path_ + "/" + name).c_str());
    } catch (const std::exception&) {
    }
    if (rmdir(path_.c_str()) != 0) {
      std::cerr << "rfdi figures: could not remove " << path_ << ": " << std::strerror(errno)
                << "\n";
    }
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::string& path() const { return path_; }
  void keep() { path_.clear(); }

 private:
  std::string path_;
};

// gnuplot in PATH, or "".
std::string find_gnuplot() {
  const char* env = std::getenv("PATH");
  std::stringstream path(env != nullptr ? env : "/usr/bin:/bin");
  for (std::string dir; std::getline(path, dir, ':');) {
    const std::string p = (dir.empty() ? "." : dir) + "/gnuplot";
    struct stat st {};
    if (stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && access(p.c_str(), X_OK) == 0) return p;
  }
  return "";
}

// Runs `gnuplot SCRIPT` in `dir`; returns its exit status (-1 if it did not exit) and what it
// wrote to stderr.
int run_gnuplot(const std::string& gnuplot, const std::string& dir, const std::string& script,
                std::string& errors) {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    const int null = open("/dev/null", O_RDWR);
    if (chdir(dir.c_str()) != 0 || null < 0 || dup2(null, 0) < 0 || dup2(null, 1) < 0 ||
        dup2(fds[1], 2) < 0) {
      _exit(127);
    }
    execl(gnuplot.c_str(), "gnuplot", script.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[1]);
  char buf[4096];
  for (ssize_t got; (got = read(fds[0], buf, sizeof buf)) != 0;) {
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) break;
    errors.append(buf, static_cast<size_t>(got));
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Why --out cannot be (re)written, or "".
std::string out_problem(const std::string& out) {
  struct stat st {};
  if (stat(out.c_str(), &st) == 0) {
    if (!S_ISDIR(st.st_mode)) return "exists and is not a directory";
    const auto names = entries(out);
    bool ours = false;
    for (const auto& n : names) ours = ours || n == kMarker;
    if (!names.empty() && !ours) {
      return "is a directory rfdi figures did not write (no " + std::string(kMarker) +
             " in it): give a new or an empty one";
    }
  } else if (errno != ENOENT) {
    return std::strerror(errno);
  }
  const std::string parent = dir_of(out);
  struct stat ps {};
  if (stat(parent.c_str(), &ps) != 0) return "no directory " + parent + ": " + std::strerror(errno);
  if (!S_ISDIR(ps.st_mode)) return parent + " is not a directory";
  if (access(parent.c_str(), W_OK | X_OK) != 0) {
    return "cannot create a directory in " + parent + ": " + std::strerror(errno);
  }
  return "";
}

// Puts the finished `tmp` in place of `out`: renamed if out does not exist, else exchanged with
// it atomically (the previous figures end in tmp, which its owner then removes).
void put_in_place(TempDir& tmp, const std::string& out) {
  if (std::rename(tmp.path().c_str(), out.c_str()) == 0) {
    tmp.keep();
    return;
  }
  if (errno != ENOTEMPTY && errno != EEXIST) {
    throw std::runtime_error(out + ": cannot rename " + tmp.path() + " into place: " +
                             std::strerror(errno));
  }
  if (renameat2(AT_FDCWD, tmp.path().c_str(), AT_FDCWD, out.c_str(), RENAME_EXCHANGE) != 0) {
    throw std::runtime_error(out + ": cannot replace it with " + tmp.path() + ": " +
                             std::strerror(errno));
  }
}

std::string strip_slashes(std::string p) {
  while (p.size() > 1 && p.back() == '/') p.pop_back();
  return p;
}

int fail(int status, const std::string& what) {
  std::cerr << "rfdi figures: " << what << "\n";
  return status;
}

}  // namespace

CLI::App* add_figures_command(CLI::App& app, FiguresFlags& f) {
  auto* c = app.add_subcommand(
      "figures",
      "Draw a run's figures like the seed paper's Figs. 2-10 (gnuplot: PNG, SVG, data and "
      "scripts) and an index.html with the report's numbers");
  c->add_option("file", f.input,
                "A recording (rfdi sim|run --record FILE.mcap): every figure — residual D[eps] "
                "with its threshold and detections, identification error, signature against the "
                "truth (also in N*m), tracking, timeline. Or a report (JSON): the timeline only; "
                "the others need a recording")
      ->required();
  c->add_option("--out", f.out,
                "The directory to write (made whole or not at all; an existing one is replaced "
                "only if empty or written by rfdi figures)")
      ->required();
  return c;
}

int draw_figures(const FiguresFlags& flags) {
  const std::string out = strip_slashes(flags.out);
  const std::string& in = flags.input;
  // Everything that can be checked is checked before anything is written.
  if (out.empty()) return fail(2, "--out: needs a directory name");
  std::string why;
  try {
    why = out_problem(out);
  } catch (const BadInput& e) {
    why = e.what();
  }
  if (!why.empty()) return fail(2, "--out " + out + ": " + why);
  const std::string gnuplot = find_gnuplot();
  if (gnuplot.empty()) {
    return fail(1, "gnuplot not found in PATH (Debian: apt-get install gnuplot-nox): it draws "
                   "the figures");
  }

  std::optional<Recorded> rec;
  Json report;
  try {
    struct stat st {};
    if (stat(in.c_str(), &st) != 0) throw BadInput(std::strerror(errno));
    if (S_ISDIR(st.st_mode)) throw BadInput("is a directory");
    std::ifstream file(in, std::ios::binary);
    if (!file) throw BadInput(std::string("cannot read: ") + std::strerror(errno));
    char head[sizeof mcap::kMagic] = {};
    file.read(head, sizeof head);
    if (file.gcount() == sizeof head && std::memcmp(head, mcap::kMagic, sizeof head) == 0) {
      rec = read_recording(in);
      report = rec->report;
    } else {
      file.clear();
      file.seekg(0);
      try {
        report = Json::parse(file);
      } catch (const Json::exception& e) {
        throw BadInput(std::string("neither an MCAP recording nor a JSON report (") + e.what() +
                       ")");
      }
      check_report(report);
    }
  } catch (const BadInput& e) {
    return fail(2, in + ": " + e.what());
  }
  if (rec && !rec->cut.empty()) {
    std::cerr << "rfdi figures: " << in << ": the recording is " << rec->cut;
    if (rec->report_replayed) {
      const int64_t steps = rec->report["steps"].get<int64_t>();
      std::cerr << "; it holds no report: its events are a replay's with its own settings, "
                << (steps > 0 ? "up to step " + std::to_string(steps - 1) : std::string("of no step"));
    } else {
      std::cerr << "; its report is whole";
    }
    std::cerr << "\n";
  }
  if (rec && rec->skipped != 0) {
    std::cerr << "rfdi figures: " << in << ": left out " << rec->skipped
              << " samples the checks reject or that repeat a step (first: " << rec->skipped_why
              << ")\n";
  }

  try {
    const std::string scenario = report["scenario"].get<std::string>();
    std::map<std::string, std::string> files;
    std::vector<Figure> drawn;
    for (const Figure& f : all_figures()) {
      if (rec || f.name == "timeline") drawn.push_back(f);
    }
    if (rec) {
      residual_figure(*rec, scenario, files);
      ident_error_figure(*rec, scenario, files);
      signature_figures(*rec, scenario, files);
      tracking_figure(*rec, scenario, files);
      if (!rec->config_text.empty()) files["config.pbtxt"] = rec->config_text;
    }
    timeline_figure(report, scenario, files);
    files["report.json"] = report.dump(2) + "\n";
    files["index.html"] = index_html(in, report, rec ? &*rec : nullptr, drawn);
    files[kMarker] = "written by rfdi figures " + std::string(record::rfdi_version()) + " (" +
                     record::rfdi_commit() + ") from " + in + "\n";

    std::string tmpl = out + ".tmp.XXXXXX";
    if (mkdtemp(tmpl.data()) == nullptr) {
      return fail(2, "--out " + out + ": cannot make " + tmpl + ": " + std::strerror(errno));
    }
    TempDir tmp(tmpl);
    const mode_t mask = umask(0);  // mkdtemp made it 0700: give it a directory's usual mode
    umask(mask);
    if (chmod(tmp.path().c_str(), 0777 & ~mask) != 0) {
      throw std::runtime_error(tmp.path() + ": chmod: " + std::strerror(errno));
    }
    for (const auto& [name, text] : files) write_file(tmp.path() + "/" + name, text);
    for (const Figure& f : drawn) {
      std::string errors;
      const int status = run_gnuplot(gnuplot, tmp.path(), f.name + ".gp", errors);
      if (status != 0) {
        return fail(1, "gnuplot " + f.name + ".gp failed (" +
                           (status < 0 ? std::string("killed") : "exit " + std::to_string(status)) +
                           "); nothing written:\n" + errors);
      }
      if (!errors.empty()) std::cerr << "rfdi figures: gnuplot " << f.name << ".gp: " << errors;
      for (const char* ext : {".png", ".svg"}) {
        struct stat st {};
        const std::string p = tmp.path() + "/" + f.name + ext;
        if (stat(p.c_str(), &st) != 0 || st.st_size == 0) {
          return fail(1, "gnuplot " + f.name + ".gp wrote no " + f.name + ext +
                             "; nothing written");
        }
      }
    }
    put_in_place(tmp, out);
    std::cout << out << "/index.html: " << drawn.size() << " figures (PNG and SVG) of "
              << scenario << (rec ? "" : ", from a report alone (the timeline)") << "\n";
    return 0;
  } catch (const BadInput& e) {
    return fail(2, e.what());
  } catch (const std::exception& e) {
    return fail(1, std::string(e.what()) + "; nothing written");
  }
}

}  // namespace rfdi
