#include "services/rfdi/recording.h"

#include <sys/stat.h>

#include <cstdio>
#include <ctime>
#include <iostream>
#include <nlohmann/json.hpp>

namespace rfdi {
namespace {

using Json = nlohmann::ordered_json;

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

std::string size_text(uint64_t bytes) {
  if (bytes >= 1000000) return fmt("%.1f MB", static_cast<double>(bytes) / 1e6);
  if (bytes >= 1000) return fmt("%.1f kB", static_cast<double>(bytes) / 1e3);
  return std::to_string(bytes) + " B";
}

// What mcap-info reports, from one scan.
struct Info {
  mcap::Scan scan;
  std::string time_base;  // the rfdi metadata's, or "" if none
  uint64_t t0 = 0;        // the time the printed times count from
  int64_t last_state_k = -1;
  uint64_t last_state_ns = 0;
  [[nodiscard]] double seconds(uint64_t ns) const {
    return static_cast<double>(static_cast<int64_t>(ns - t0)) * 1e-9;
  }
  [[nodiscard]] bool whole() const { return scan.complete && scan.problems.empty(); }
};

Info read(const std::string& path) {
  Info in;
  std::string last_state;
  const auto state = static_cast<uint16_t>(record::Channel::kState);
  in.scan = mcap::scan_file(path, [&](const mcap::MessageView& m) {
    if (m.channel != state) return;
    last_state.assign(reinterpret_cast<const char*>(m.data), m.size);
    in.last_state_ns = m.log_ns;
  });
  for (const auto& m : in.scan.metadata) {
    if (m.name == "rfdi" && m.values.count("time_base") != 0)
      in.time_base = m.values.at("time_base");
  }
  // Simulated time is the run's own clock (0 at step 0); wall time counts from the first message.
  in.t0 = in.time_base == "simulated" ? 0 : in.scan.start_ns;
  if (!last_state.empty() && record::find_channel(in.scan, record::Channel::kState) != nullptr) {
    mcap::MessageView v;
    v.data = reinterpret_cast<const uint8_t*>(last_state.data());
    v.size = last_state.size();
    msg::JointState s;
    if (record::decode(v, s)) in.last_state_k = s.k();
  }
  return in;
}

std::string where_it_stopped(const Info& in) {
  const auto& s = in.scan;
  if (s.chunks.empty()) return "truncated before its first whole chunk: no messages";
  return "truncated after chunk " + std::to_string(s.chunks.size()) +
         " at t = " + fmt("%.3f", in.seconds(s.chunks.back().end_ns)) + " s";
}

Json to_json(const std::string& path, const Info& in) {
  const auto& s = in.scan;
  Json j;
  j["path"] = path;
  j["bytes"] = s.size;
  j["library"] = s.library;
  j["complete"] = s.complete;
  j["truncated_after_chunk"] = s.complete ? Json(nullptr) : Json(s.chunks.size());
  j["t_end_s"] = s.chunks.empty() ? Json(nullptr) : Json(in.seconds(s.chunks.back().end_ns));
  j["stopped"] = s.stopped;
  j["time_base"] = in.time_base;
  j["chunks"] = s.chunks.size();
  j["messages"] = s.messages;
  j["start_s"] = s.messages > 0 ? Json(in.seconds(s.start_ns)) : Json(nullptr);
  j["end_s"] = s.messages > 0 ? Json(in.seconds(s.end_ns)) : Json(nullptr);
  j["last_state_step"] = in.last_state_k >= 0 ? Json(in.last_state_k) : Json(nullptr);
  Json channels = Json::array();
  for (const auto& [id, c] : s.channels) {
    const auto schema = s.schemas.find(c.schema_id);
    channels.push_back({{"id", id},
                        {"topic", c.topic},
                        {"type", schema != s.schemas.end() ? schema->second.name : ""},
                        {"messages", s.counts.count(id) != 0 ? s.counts.at(id) : 0}});
  }
  j["channels"] = channels;
  Json attachments = Json::array();
  for (const auto& a : s.attachments) {
    attachments.push_back(
        {{"name", a.name}, {"media_type", a.media_type}, {"bytes", a.data.size()}});
  }
  j["attachments"] = attachments;
  Json metadata = Json::object();
  for (const auto& m : s.metadata) metadata[m.name] = m.values;
  j["metadata"] = metadata;
  j["problems"] = s.problems;
  return j;
}

void print(const std::string& path, const Info& in) {
  const auto& s = in.scan;
  std::cout << path << ": " << size_text(s.size) << ", written by " << s.library << "\n";
  if (s.complete) {
    std::cout << "complete: summary, footer and closing magic; CRCs, indexes and summary "
              << (s.problems.empty() ? "consistent" : "INCONSISTENT (below)") << "\n";
  } else {
    std::cout << where_it_stopped(in) << " (" << s.read_to << " of " << s.size
              << " bytes read): " << s.stopped << "\n";
  }
  std::cout << "messages: " << s.messages << " in " << s.chunks.size() << " chunks";
  if (s.messages > 0) {
    std::cout << ", t = " << fmt("%.3f", in.seconds(s.start_ns)) << " .. "
              << fmt("%.3f", in.seconds(s.end_ns)) << " s";
  }
  std::cout << " (time base " << (in.time_base.empty() ? "unknown" : in.time_base);
  if (in.time_base == "wall" && s.messages > 0) {
    const time_t t = static_cast<time_t>(s.start_ns / 1000000000ull);
    char date[32];
    std::strftime(date, sizeof date, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
    std::cout << ", t = 0 at " << date;
  }
  std::cout << ")\n";
  if (in.last_state_k >= 0) {
    std::cout << "last plant state: step " << in.last_state_k
              << " (logged at t = " << fmt("%.3f", in.seconds(in.last_state_ns)) << " s)\n";
  }
  std::cout << "channels:\n";
  std::printf("  %3s  %-30s %-34s %9s\n", "id", "topic", "type", "messages");
  for (const auto& [id, c] : s.channels) {
    const auto schema = s.schemas.find(c.schema_id);
    std::printf("  %3u  %-30s %-34s %9llu\n", id, c.topic.c_str(),
                schema != s.schemas.end() ? schema->second.name.c_str() : "",
                static_cast<unsigned long long>(s.counts.count(id) != 0 ? s.counts.at(id) : 0));
  }
  std::fflush(stdout);
  if (!s.attachments.empty()) {
    std::cout << "attachments:";
    for (const auto& a : s.attachments) {
      std::cout << " " << a.name << " (" << a.media_type << ", " << size_text(a.data.size()) << ")";
    }
    std::cout << "\n";
  }
  for (const auto& m : s.metadata) {
    std::cout << "metadata " << m.name << ":";
    for (const auto& [k, v] : m.values) std::cout << " " << k << "=" << v;
    std::cout << "\n";
  }
  for (const auto& p : s.problems) std::cout << "problem: " << p << "\n";
}

}  // namespace

SimRecording::SimRecording(const std::string& path, const SystemParams& p,
                           const config::Config& merged)
    : w_(path, record::run_info(p, "sim", "simulated", record::config_text(merged, "rfdi sim"), 0)),
      rec_(w_, p) {}

CLI::App* add_mcap_info_command(CLI::App& app, McapInfoFlags& f) {
  auto* c = app.add_subcommand(
      "mcap-info", "Show what a recording (--record) holds, and where one cut off stops");
  c->add_option("file", f.path, "The MCAP file")->required();
  c->add_flag("--json", f.json, "Print it as one JSON object");
  return c;
}

int mcap_info(const McapInfoFlags& f) {
  Info in;
  try {
    in = read(f.path);
  } catch (const mcap::McapError& e) {
    std::cerr << "rfdi mcap-info: " << e.what() << "\n";
    return 2;
  }
  if (f.json) {
    std::cout << to_json(f.path, in).dump(2) << "\n";
  } else {
    print(f.path, in);
  }
  return in.whole() ? 0 : 1;
}

}  // namespace rfdi
