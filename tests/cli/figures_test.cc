// `rfdi figures`, run as a real process on a short recording of a paper scenario (`rfdi sim
// --record`, with --trace and --report beside it): every figure is drawn as PNG and SVG; the
// residual figure's data equals, value for value, the residual the trace took from the
// simulation in process (a second route: no CDR, no MCAP); its threshold is the configured one;
// the detection instants and index.html's numbers are the report's. Bad input is refused with
// exit 2 naming it, a failing or missing gnuplot with exit 1, and --out is never left half
// written.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <tinyxml2.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli/run_rfdi.h"

namespace {

using rfdi::clitest::Result;
using rfdi::clitest::rfdi;
using rfdi::clitest::read_file;

namespace fs = std::filesystem;

std::string read(const fs::path& p) { return read_file(p.string()); }

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::stringstream s(line);
  for (std::string f; std::getline(s, f, sep);) out.push_back(f);
  return out;
}

// The data rows of a gnuplot data file (comments and blank lines skipped), as fields.
std::vector<std::vector<std::string>> rows(const fs::path& p) {
  std::vector<std::vector<std::string>> out;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string x; s >> x;) f.push_back(x);
    out.push_back(f);
  }
  return out;
}

// Every src and href under `e` (index.html links only files beside it).
void links(const tinyxml2::XMLElement* e, std::vector<std::string>& out) {
  for (; e != nullptr; e = e->NextSiblingElement()) {
    for (const char* attr : {"src", "href"}) {
      if (const char* v = e->Attribute(attr)) out.push_back(v);
    }
    links(e->FirstChildElement(), out);
  }
}

std::string g9(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

// The configured thresholds: not the paper scenario's own (0.0375, 0.0132), so that a figure
// showing those would fail.
constexpr double kMu1 = 0.04, kMu2 = 0.015;
const char* const kFigures[] = {"residual", "ident_error", "signature", "signature_nm", "tracking",
                                "timeline"};

// One directory per test (the tests of this file may run at once), with a 5 s free-swinging run
// of the paper's scenario (faults moved to 2 s and 3 s) recorded, traced and reported.
class Figures : public testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "rfdi-figures-test.XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
    mcap_ = dir_ / "run.mcap";
    trace_ = dir_ / "run.csv";
    report_ = dir_ / "run.json";
    const Result r = rfdi("sim --config deploy/scenarios/paper_free_swinging.pbtxt --duration 5 "
                          "--fault joint=1,type=free_swinging,onset=2 "
                          "--fault joint=2,type=free_swinging,onset=3 --set detector.mu=" +
                          g9(kMu1) + "," + g9(kMu2) + " --record " + mcap_.string() +
                          " --trace " + trace_.string() + " --report " + report_.string());
    ASSERT_EQ(r.status, 0) << r.output;
    report_json_ = nlohmann::json::parse(read(report_));
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Nothing but what the test made: no figures directory, no temporary one beside it.
  void expect_nothing_written(const fs::path& out) {
    EXPECT_FALSE(fs::exists(out)) << out;
    for (const auto& e : fs::directory_iterator(out.parent_path())) {
      EXPECT_EQ(e.path().filename().string().find(out.filename().string() + ".tmp"),
                std::string::npos)
          << e.path();
    }
  }

  fs::path dir_, mcap_, trace_, report_;
  nlohmann::json report_json_;
};

void expect_png_and_svg(const fs::path& out, const std::string& name) {
  const std::string png = read(out / (name + ".png"));
  ASSERT_GT(png.size(), 1000u) << name;
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << name;
  tinyxml2::XMLDocument svg;
  ASSERT_EQ(svg.LoadFile((out / (name + ".svg")).c_str()), tinyxml2::XML_SUCCESS)
      << name << ": " << svg.ErrorStr();
  ASSERT_NE(svg.RootElement(), nullptr);
  EXPECT_STREQ(svg.RootElement()->Name(), "svg") << name;
  EXPECT_TRUE(fs::is_regular_file(out / (name + ".gp"))) << name;
}

TEST_F(Figures, EveryFigureOfARecording) {
  const fs::path out = dir_ / "figures";
  const Result r = rfdi("figures " + mcap_.string() + " --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* name : kFigures) expect_png_and_svg(out, name);
  for (const char* data : {"residual.dat", "detections.dat", "ident_error.dat", "signature.dat",
                           "tracking.dat", "timeline.dat", "report.json", "config.pbtxt"}) {
    EXPECT_TRUE(fs::is_regular_file(out / data)) << data;
  }
  // The report in DIR is the recording's, which is the one rfdi sim wrote.
  EXPECT_EQ(nlohmann::json::parse(read(out / "report.json")), report_json_);
}

TEST_F(Figures, ResidualDataIsTheTracesValueForValueWithTheConfiguredThreshold) {
  const fs::path out = dir_ / "figures";
  const Result r = rfdi("figures " + mcap_.string() + " --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  // The trace: t, then per column group one value per joint (header names them).
  std::ifstream in(trace_);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  const auto head = split(line, ',');
  auto col = [&](const std::string& name) {
    for (size_t i = 0; i < head.size(); ++i) {
      if (head[i] == name) return i;
    }
    ADD_FAILURE() << "no trace column " << name;
    return size_t{0};
  };
  const size_t eps[] = {col("eps1"), col("eps2")}, dz[] = {col("D1"), col("D2")};
  std::vector<std::vector<std::string>> trace;
  while (std::getline(in, line)) trace.push_back(split(line, ','));

  const auto data = rows(out / "residual.dat");
  ASSERT_EQ(data.size(), trace.size());
  ASSERT_EQ(data.size(), 5000u);
  const double mu[] = {kMu1, kMu2};
  int above = 0;
  for (size_t k = 0; k < data.size(); ++k) {
    const auto& d = data[k];
    ASSERT_EQ(d.size(), 2u + 3 * 2) << "row " << k;
    EXPECT_EQ(std::stoll(d[1]), static_cast<long long>(k));
    EXPECT_NEAR(std::stod(d[0]), std::stod(trace[k][0]), 5e-4) << "row " << k;
    for (int i = 0; i < 2; ++i) {
      // The trace prints 9 digits; the figure's data every digit of the same double.
      EXPECT_EQ(g9(std::stod(d[2 + 3 * i])), trace[k][eps[i]]) << "eps, row " << k;
      EXPECT_EQ(g9(std::stod(d[3 + 3 * i])), trace[k][dz[i]]) << "D[eps], row " << k;
      EXPECT_EQ(std::stod(d[4 + 3 * i]), mu[i]) << "mu, row " << k;
      above += std::stod(d[3 + 3 * i]) > 0;
    }
  }
  EXPECT_GT(above, 100);  // the faults show in D[eps]
  // The threshold line is drawn from that column; the detections are drawn from their file.
  const std::string gp = read(out / "residual.gp");
  EXPECT_NE(gp.find("\"\" using 1:5 with lines"), std::string::npos) << gp;
  EXPECT_NE(gp.find("\"\" using 1:8 with lines"), std::string::npos) << gp;
  EXPECT_NE(gp.find("\"detections.dat\" using 3:"), std::string::npos) << gp;
}

TEST_F(Figures, DetectionInstantsAreTheReports) {
  const fs::path out = dir_ / "figures";
  const Result r = rfdi("figures " + mcap_.string() + " --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::vector<std::pair<int, double>> expected;
  for (const char* list : {"detections", "false_alarms"}) {
    for (const auto& d : report_json_[list]) {
      expected.emplace_back(d["joint"].get<int>(), d["t_s"].get<double>());
    }
  }
  std::sort(expected.begin(), expected.end());
  ASSERT_EQ(report_json_["detections"].size(), 2u);  // both faults detected
  std::vector<std::pair<int, double>> drawn;
  for (const auto& d : rows(out / "detections.dat")) {
    ASSERT_EQ(d.size(), 5u);
    drawn.emplace_back(std::stoi(d[0]), std::stod(d[2]));
    // D[eps] at the detection is above the joint's configured threshold.
    EXPECT_GT(std::stod(d[3]), std::stod(d[4]));
    EXPECT_EQ(std::stod(d[4]), d[0] == "1" ? kMu1 : kMu2);
  }
  std::sort(drawn.begin(), drawn.end());
  EXPECT_EQ(drawn, expected);
  // Each is marked by a line in the residual figure (and the others).
  for (const char* gp : {"residual.gp", "ident_error.gp", "signature.gp"}) {
    const std::string script = read(out / gp);
    for (const auto& d : report_json_["detections"]) {
      EXPECT_NE(script.find("set arrow from " + d["t_s"].dump() + ", graph 0"), std::string::npos)
          << gp << " " << d.dump();
    }
  }
  // The observer runs from the first detection (identifier.start AT_DETECTION): the
  // identification error starts there.
  const auto err = rows(out / "ident_error.dat");
  ASSERT_FALSE(err.empty());
  EXPECT_NEAR(std::stod(err[0][0]), expected[0].second, 2e-3);
}

TEST_F(Figures, SignatureAndTrackingAreTheTracesToo) {
  const fs::path out = dir_ / "figures";
  const Result r = rfdi("figures " + mcap_.string() + " --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(trace_);
  std::string line;
  std::getline(in, line);
  const auto head = split(line, ',');
  auto col = [&](const std::string& name) {
    return static_cast<size_t>(std::find(head.begin(), head.end(), name) - head.begin());
  };
  std::vector<std::vector<std::string>> trace;
  while (std::getline(in, line)) trace.push_back(split(line, ','));
  const auto sig = rows(out / "signature.dat");
  const auto track = rows(out / "tracking.dat");
  ASSERT_EQ(sig.size(), trace.size());
  ASSERT_EQ(track.size(), trace.size());
  std::map<long long, std::vector<std::string>> err;
  for (const auto& e : rows(out / "ident_error.dat")) err[std::stoll(e[1])] = e;
  for (size_t k = 0; k < trace.size(); ++k) {
    for (int i = 0; i < 2; ++i) {
      const std::string j = std::to_string(i + 1);
      const auto& s = sig[k];
      EXPECT_EQ(g9(std::stod(s[4 + 4 * i])), trace[k][col("zeta" + j)]) << "row " << k;
      EXPECT_EQ(g9(std::stod(track[k][2 + 2 * i])), trace[k][col("q" + j)]) << "row " << k;
      if (s[3 + 4 * i] == "NaN") {  // the observer not running: the trace shows zeros
        EXPECT_EQ(trace[k][col("zeta_hat" + j)], "0") << "row " << k;
        EXPECT_EQ(err.count(static_cast<long long>(k)), 0u) << "row " << k;
        continue;
      }
      EXPECT_EQ(g9(std::stod(s[3 + 4 * i])), trace[k][col("zeta_hat" + j)]) << "row " << k;
      EXPECT_EQ(g9(std::stod(s[5 + 4 * i])), trace[k][col("zeta_hat_tau" + j)]) << "row " << k;
      // zeta~ = zeta_bar - zeta^ (seed eq. 13), of the same step's values.
      ASSERT_EQ(err.count(static_cast<long long>(k)), 1u) << "row " << k;
      EXPECT_EQ(std::stod(err[static_cast<long long>(k)][2 + i]),
                std::stod(s[2 + 4 * i]) - std::stod(s[3 + 4 * i]))
          << "row " << k;
    }
  }
}

TEST_F(Figures, IndexShowsTheReportsNumbers) {
  const fs::path out = dir_ / "figures";
  const Result r = rfdi("figures " + mcap_.string() + " --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string html = read(out / "index.html");
  tinyxml2::XMLDocument doc;  // well-formed: every element closed
  ASSERT_EQ(doc.Parse(html.c_str()), tinyxml2::XML_SUCCESS) << doc.ErrorStr();
  auto shows = [&](const nlohmann::json& number, const std::string& what) {
    const std::string exact = number.is_number_float() ? "title=\"" + number.dump() + "\""
                                                        : ">" + number.dump() + "<";
    EXPECT_NE(html.find(exact), std::string::npos) << what << " " << exact;
  };
  EXPECT_NE(html.find("<h1>paper_free_swinging</h1>"), std::string::npos);
  for (const auto& d : report_json_["detections"]) {
    shows(d["t_s"], "detection time");
    shows(d["delay_ms"], "detection delay");
  }
  ASSERT_FALSE(report_json_["identification"].empty());
  for (const auto& w : report_json_["identification"]) {
    if (w["rms_error_nm"].is_null()) continue;
    shows(w["rms_error_nm"], "identification error");
    shows(w["relative_rms_error"], "relative identification error");
  }
  ASSERT_FALSE(report_json_["diagnoses"].empty());
  for (const auto& d : report_json_["diagnoses"]) {
    shows(d["t_s"], "diagnosis time");
    EXPECT_NE(html.find("<td>" + d["class"].get<std::string>() + "</td>"), std::string::npos);
  }
  for (const auto& a : report_json_["alerts"]) shows(a["id"], "alert id");
  for (const auto& x : report_json_["tracking_rms_error_rad"]) shows(x, "tracking error");
  for (const char* name : kFigures) {
    EXPECT_NE(html.find(std::string("<img src=\"") + name + ".png\""), std::string::npos) << name;
  }
  // The page has no script; what could fail to load in a browser is a missing file it names.
  std::vector<std::string> named;
  links(doc.RootElement(), named);
  EXPECT_GE(named.size(), 6u * 4);
  for (const auto& n : named) EXPECT_TRUE(fs::is_regular_file(out / n)) << n;
  EXPECT_EQ(html.find("<script"), std::string::npos);
  // Every event of the report is on the timeline.
  size_t events = 0;
  for (const char* list :
       {"faults", "detections", "false_alarms", "diagnoses", "responses", "alerts"}) {
    events += report_json_[list].size();
  }
  size_t drawn = 0;  // kinds 1..10: events; 11: their labels
  for (const auto& e : rows(out / "timeline.dat")) drawn += std::stoi(e[0]) <= 10;
  EXPECT_EQ(drawn, events);
}

TEST_F(Figures, AReportAloneDrawsTheTimeline) {
  const fs::path out = dir_ / "from-report";
  const Result r = rfdi("figures " + report_.string() + " --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  expect_png_and_svg(out, "timeline");
  EXPECT_FALSE(fs::exists(out / "residual.png"));
  const std::string html = read(out / "index.html");
  EXPECT_NE(html.find("they need a recording"), std::string::npos);
  EXPECT_NE(html.find("title=\"" + report_json_["detections"][0]["delay_ms"].dump() + "\""),
            std::string::npos);
  // Drawn again from the recording into the same directory: replaced whole.
  const Result again = rfdi("figures " + mcap_.string() + " --out " + out.string());
  ASSERT_EQ(again.status, 0) << again.output;
  expect_png_and_svg(out, "residual");
  EXPECT_EQ(read(out / "index.html").find("they need a recording"), std::string::npos);
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
}

// A recording cut off mid-way (a killed run, a truncated copy) has no report: it is drawn up to
// its last whole chunk, with the events of a replay (rfdi replay, run here as a second
// computation); its residual data is the whole recording's, row for row, up to there.
TEST_F(Figures, ACutRecordingIsDrawnUpToItsLastWholeChunkWithAReplaysEvents) {
  const std::string bytes = read(mcap_);
  const fs::path cut = dir_ / "cut.mcap";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() * 3 / 4);
  const fs::path whole_out = dir_ / "whole", cut_out = dir_ / "figures";
  ASSERT_EQ(rfdi("figures " + mcap_.string() + " --out " + whole_out.string()).status, 0);
  const Result r = rfdi("figures " + cut.string() + " --out " + cut_out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("the recording is incomplete: read up to its chunk 3, then the file ends"), std::string::npos) << r.output;
  for (const char* name : kFigures) expect_png_and_svg(cut_out, name);

  const auto whole = rows(whole_out / "residual.dat"), part = rows(cut_out / "residual.dat");
  ASSERT_GT(part.size(), 1000u);
  ASSERT_LT(part.size(), whole.size());
  for (size_t k = 0; k < part.size(); ++k) ASSERT_EQ(part[k], whole[k]) << "row " << k;

  // Its report is the replay's of the same file (the same code, replayed_report: the independent
  // checks are the residual rows above and the detection below), and says less than the whole
  // run's: of the
  // chunks of 1 s each, three are whole, so the joint 1 fault at 2 s is detected before the cut
  // and the joint 2 fault at 3 s is not.
  const Result replay = rfdi("replay " + cut.string() + " --report " + (dir_ / "replay.json").string());
  ASSERT_EQ(replay.status, 0) << replay.output;
  nlohmann::json replayed = nlohmann::json::parse(read(dir_ / "replay.json"));
  replayed.erase("replay");
  nlohmann::json drawn = nlohmann::json::parse(read(cut_out / "report.json"));
  for (auto* j : {&replayed, &drawn}) j->erase("timing");
  EXPECT_EQ(drawn, replayed);
  ASSERT_EQ(drawn["steps"].get<int64_t>(), static_cast<int64_t>(part.size()));
  ASSERT_EQ(report_json_["detections"].size(), 2u) << report_json_["detections"].dump();
  ASSERT_EQ(drawn["detections"].size(), 1u) << drawn["detections"].dump() << " in " << part.size() << " steps";
  EXPECT_EQ(drawn["detections"][0], report_json_["detections"][0]);

  // Cut in its summary (the footer's last bytes gone): the data, the report with it, is whole,
  // and it is the report drawn.
  const fs::path tail = dir_ / "tail.mcap";
  std::ofstream(tail, std::ios::binary) << bytes.substr(0, bytes.size() - 20);
  const Result t = rfdi("figures " + tail.string() + " --out " + (dir_ / "tail").string());
  ASSERT_EQ(t.status, 0) << t.output;
  EXPECT_NE(t.output.find("its report is whole"), std::string::npos) << t.output;
  EXPECT_EQ(nlohmann::json::parse(read(dir_ / "tail" / "report.json")), report_json_);

  // A byte flipped inside the second chunk: drawn up to the first, naming the damage.
  std::string flipped = bytes;
  flipped[bytes.size() / 3] ^= 0x55;
  const fs::path damaged = dir_ / "damaged.mcap";
  std::ofstream(damaged, std::ios::binary) << flipped;
  const Result d = rfdi("figures " + damaged.string() + " --out " + (dir_ / "damaged").string());
  EXPECT_EQ(d.status, 0) << d.output;
  EXPECT_NE(d.output.find("the recording is incomplete: read up to its chunk 1, then chunk 2 at offset"),
            std::string::npos)
      << d.output;
  EXPECT_NE(d.output.find("CRC mismatch"), std::string::npos) << d.output;
  const std::string index = read(cut_out / "index.html");
  EXPECT_NE(index.find("The recording is incomplete: read up to its chunk 3"), std::string::npos);
  EXPECT_NE(index.find("a replay of it with its own settings"), std::string::npos);
}

TEST_F(Figures, BadInputIsNamedAndWritesNothing) {
  const fs::path out = dir_ / "figures";
  auto bad = [&](const std::string& input, const std::string& message) {
    const Result r = rfdi("figures " + input + " --out " + out.string());
    EXPECT_EQ(r.status, 2) << input << "\n" << r.output;
    EXPECT_NE(r.output.find(input + ": " + message), std::string::npos) << r.output;
    expect_nothing_written(out);
  };
  bad((dir_ / "missing.mcap").string(), "No such file or directory");
  bad(dir_.string(), "is a directory");
  // A recording cut off before its first whole chunk: no samples to draw.
  const std::string bytes = read(mcap_);
  const fs::path cut = dir_ / "cut.mcap";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, 2000);
  bad(cut.string(), "the recording is cut off before its first whole chunk");
  const fs::path garbage = dir_ / "garbage.bin";
  std::ofstream(garbage) << "not a recording\n";
  bad(garbage.string(), "neither an MCAP recording nor a JSON report");
  const fs::path empty = dir_ / "empty.json";
  std::ofstream(empty) << "";
  bad(empty.string(), "neither an MCAP recording nor a JSON report");
  const fs::path not_report = dir_ / "other.json";
  std::ofstream(not_report) << "{\"scenario\": \"x\"}";
  bad(not_report.string(), "not an rfdi report");
  auto broken = report_json_;
  broken["detections"][0].erase("t_s");
  const fs::path no_time = dir_ / "no_time.json";
  std::ofstream(no_time) << broken.dump();
  bad(no_time.string(), "not an rfdi report: an entry of \"detections\" without a number \"t_s\"");

  // --out: under a missing directory; a file; a directory of something else (left as it was).
  const Result nodir = rfdi("figures " + mcap_.string() + " --out " + (dir_ / "no/such").string());
  EXPECT_EQ(nodir.status, 2) << nodir.output;
  EXPECT_NE(nodir.output.find("--out " + (dir_ / "no/such").string() + ": no directory"),
            std::string::npos)
      << nodir.output;
  const Result file = rfdi("figures " + mcap_.string() + " --out " + trace_.string());
  EXPECT_EQ(file.status, 2) << file.output;
  EXPECT_NE(file.output.find("exists and is not a directory"), std::string::npos) << file.output;
  const fs::path other = dir_ / "other";
  fs::create_directory(other);
  std::ofstream(other / "notes.txt") << "mine\n";
  const Result foreign = rfdi("figures " + mcap_.string() + " --out " + other.string());
  EXPECT_EQ(foreign.status, 2) << foreign.output;
  EXPECT_NE(foreign.output.find("did not write"), std::string::npos) << foreign.output;
  EXPECT_EQ(read(other / "notes.txt"), "mine\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(other), fs::directory_iterator()), 1);
}

TEST_F(Figures, MissingOrFailingGnuplotWritesNothing) {
  const fs::path out = dir_ / "figures";
  const Result missing = rfdi("figures " + mcap_.string() + " --out " + out.string(),
                              "PATH=" + (dir_ / "nowhere").string());
  EXPECT_EQ(missing.status, 1) << missing.output;
  EXPECT_NE(missing.output.find("gnuplot not found in PATH"), std::string::npos) << missing.output;
  expect_nothing_written(out);
  // A gnuplot that fails on the third figure: the two drawn before go too.
  const fs::path bin = dir_ / "bin";
  fs::create_directory(bin);
  std::ofstream(bin / "gnuplot") << "#!/bin/sh\ncase \"$1\" in signature.gp) echo \"$1\", line 7: "
                                    "boom >&2; exit 1;; esac\n"
                                    "touch \"${1%.gp}.png\" \"${1%.gp}.svg\"\n"
                                    "echo x > \"${1%.gp}.png\"; echo x > \"${1%.gp}.svg\"\n";
  fs::permissions(bin / "gnuplot", fs::perms::owner_all);
  const Result failing = rfdi("figures " + mcap_.string() + " --out " + out.string(),
                              "PATH=" + bin.string() + ":/usr/bin:/bin");
  EXPECT_EQ(failing.status, 1) << failing.output;
  EXPECT_NE(failing.output.find("gnuplot signature.gp failed (exit 1)"), std::string::npos)
      << failing.output;
  EXPECT_NE(failing.output.find("line 7: boom"), std::string::npos) << failing.output;
  expect_nothing_written(out);
}

}  // namespace
