#include "common/record/recording.h"

#include <fastrtps/config.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "common/dds/names.h"

namespace rfdi {
extern const char* const kRfdiIdl;  // generated from idl/rfdi.idl (CMakeLists.txt)
extern const char* const kRfdiVersion;
extern const char* const kRfdiCommit;
}  // namespace rfdi

namespace rfdi::record {
namespace {

namespace topic = dds::topic;

std::unique_ptr<eprosima::fastdds::dds::TopicDataType> make_type(Channel c) {
  switch (c) {
    case Channel::kState:
      return std::make_unique<msg::JointStatePubSubType>();
    case Channel::kTruth:
      return std::make_unique<msg::PlantTruthPubSubType>();
    case Channel::kInject:
      return std::make_unique<msg::FaultInjectionPubSubType>();
    case Channel::kInjected:
      return std::make_unique<msg::InjectionResultPubSubType>();
    case Channel::kTorque:
      return std::make_unique<msg::TorqueCommandPubSubType>();
    case Channel::kResidual:
      return std::make_unique<msg::ResidualPubSubType>();
    case Channel::kDetection:
      return std::make_unique<msg::FaultDetectionPubSubType>();
    case Channel::kSignature:
      return std::make_unique<msg::FaultSignaturePubSubType>();
    case Channel::kDiagnosis:
      return std::make_unique<msg::FaultDiagnosisPubSubType>();
    case Channel::kAccommodation:
      return std::make_unique<msg::AccommodationCommandPubSubType>();
    case Channel::kStatus:
      return std::make_unique<msg::SupervisorStatusPubSubType>();
    case Channel::kAlert:
      return std::make_unique<msg::AlertPubSubType>();
    case Channel::kAck:
      return std::make_unique<msg::AlertAckPubSubType>();
    case Channel::kHealth:
      return std::make_unique<msg::HeartbeatPubSubType>();
  }
  return nullptr;
}

}  // namespace

const std::array<ChannelSpec, kChannels>& channel_specs() {
  static const std::array<ChannelSpec, kChannels> specs = {{
      {Channel::kState, topic::kState, "rfdi::msg::JointState", "plant"},
      {Channel::kTruth, topic::kTruth, "rfdi::msg::PlantTruth", "plant"},
      {Channel::kInject, topic::kInject, "rfdi::msg::FaultInjection", "operator (rfdi inject)"},
      {Channel::kInjected, topic::kInjected, "rfdi::msg::InjectionResult", "plant"},
      {Channel::kTorque, topic::kTorque, "rfdi::msg::TorqueCommand", "controller"},
      {Channel::kResidual, topic::kResidual, "rfdi::msg::Residual", "detector"},
      {Channel::kDetection, topic::kDetection, "rfdi::msg::FaultDetection", "detector"},
      {Channel::kSignature, topic::kSignature, "rfdi::msg::FaultSignature", "identifier"},
      {Channel::kDiagnosis, topic::kDiagnosis, "rfdi::msg::FaultDiagnosis", "supervisor"},
      {Channel::kAccommodation, topic::kAccommodation, "rfdi::msg::AccommodationCommand",
       "supervisor"},
      {Channel::kStatus, topic::kStatus, "rfdi::msg::SupervisorStatus", "supervisor"},
      {Channel::kAlert, topic::kAlert, "rfdi::msg::Alert", "supervisor, controller, plant"},
      {Channel::kAck, topic::kAck, "rfdi::msg::AlertAck", "operator (rfdi ack)"},
      {Channel::kHealth, topic::kHealth, "rfdi::msg::Heartbeat", "every service"},
  }};
  return specs;
}

const ChannelSpec& spec(Channel c) { return channel_specs()[static_cast<size_t>(c) - 1]; }

const char* idl_text() { return kRfdiIdl; }
const char* rfdi_version() { return kRfdiVersion; }
const char* rfdi_commit() { return kRfdiCommit; }

std::string config_text(const config::Config& merged, const std::string& who) {
  std::string text;
  google::protobuf::TextFormat::PrintToString(merged, &text);
  return "# The layered configuration of this run, written by " + who + ".\n" + text;
}

RunInfo run_info(const SystemParams& p, const std::string& mode, const std::string& time_base,
                 const std::string& config_text, uint64_t log_ns) {
  char dt[32], duration[32];
  std::snprintf(dt, sizeof dt, "%.17g", p.dt);
  std::snprintf(duration, sizeof duration, "%.17g", p.duration_s);
  RunInfo r{mode, time_base, config_text, {}, log_ns};
  r.values = {{"scenario", p.scenario},           {"seed", std::to_string(p.seed)},
              {"steps", std::to_string(p.steps)}, {"dt_s", dt},
              {"duration_s", duration},           {"joints", std::to_string(p.plant.q0.size())}};
  return r;
}

Writer::Writer(const std::string& path, const RunInfo& run, mcap::WriterOptions options)
    : w_(path, [&] {
        if (options.library.empty()) {
          options.library = std::string("rfdi ") + kRfdiVersion + " (" + kRfdiCommit + ")";
        }
        return options;
      }()) {
  // One schema per type, each the whole IDL file (self-contained: no includes, as the omgidl
  // encoding asks), named by its type.
  std::map<std::string, uint16_t> schema_of;
  uint32_t largest = 0;
  for (const auto& s : channel_specs()) {
    auto& id = schema_of[s.type];
    if (id == 0) id = w_.add_schema(s.type, "omgidl", kRfdiIdl);
    const uint16_t ch = w_.add_channel(id, s.topic, "cdr", {{"owner", s.owner}});
    if (ch != static_cast<uint16_t>(s.id)) throw mcap::McapError("channel ids out of order");
    types_[ch - 1] = make_type(s.id);
    largest = std::max(largest, types_[ch - 1]->m_typeSize);
  }
  payload_.reserve(largest);
  w_.add_attachment("config.pbtxt", "text/plain", run.log_ns, 0, run.config_text);
  std::map<std::string, std::string> meta = run.values;
  meta["rfdi_version"] = kRfdiVersion;
  meta["rfdi_commit"] = kRfdiCommit;
  meta["fastdds_version"] = FASTRTPS_VERSION_STR;
  meta["mode"] = run.mode;
  meta["time_base"] = run.time_base;
  w_.add_metadata("rfdi", meta);
}

void Writer::write_payload(Channel c, void* m, uint64_t publish_ns, uint64_t log_ns,
                           uint32_t sequence) {
  auto& type = *types_[static_cast<size_t>(c) - 1];
  // Fast CDR skips alignment padding without writing it: what the last sample left there would
  // be recorded (and a DDS writer's buffer sends whatever it held). Zeroed, every sample's bytes
  // follow from its values alone.
  std::memset(payload_.data, 0, payload_.length);
  payload_.length = 0;
  if (!type.serialize(m, &payload_)) {
    ++unserializable_;
    return;
  }
  w_.write(static_cast<uint16_t>(c), sequence, log_ns, publish_ns, payload_.data, payload_.length);
}

void Writer::finish(const std::string& report_json, uint64_t log_ns) {
  w_.add_attachment("report.json", "application/json", log_ns, 0, report_json);
  w_.finish();
}

const mcap::ChannelInfo* find_channel(const mcap::Scan& s, Channel c) {
  const auto it = s.channels.find(static_cast<uint16_t>(c));
  if (it == s.channels.end() || it->second.topic != spec(c).topic) return nullptr;
  return &it->second;
}

}  // namespace rfdi::record
