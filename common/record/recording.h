// An rfdi recording: every topic of common/dds/names.h as an MCAP channel (mcap_writer.h), each
// sample as the CDR bytes DDS puts on the wire (the generated PubSubType's serialize: the 4-byte
// encapsulation header, then XCDR1 little-endian; the alignment padding zeroed, where a DDS
// writer sends whatever its buffer held, so that a sample's bytes follow from its values alone
// and two recordings of one run compare byte for byte), with its schema: encoding "omgidl", the
// type's scoped name (e.g. rfdi::msg::JointState), the text of idl/rfdi.idl embedded at build
// time. Message encoding "cdr". Any MCAP reader with an OMG IDL decoder reads it (the tests read it
// with the TypeScript MCAP library, tests/mcap-reader/).
//
// Layout (README "Recordings"): header; the schemas and channels (ids 1..14 in the order of
// Channel below, the same in every recording, messages or not); an attachment
// "config.pbtxt" (the layered configuration of the run) and a metadata record "rfdi" (versions,
// mode, time base, scenario); the messages in chunks of 1 MiB or 1 s of log time; at the end an
// attachment "report.json" (the run's report), the summary and the footer. A recording cut off
// by a kill holds everything up to its last whole chunk, configuration included.
//
// Times: `rfdi run` records each sample's source timestamp as its publish time and its reception
// by the recorder as its log time (wall clock, ns since the Unix epoch; time_base "wall"); `rfdi
// sim` records both as the simulated time k * dt (ns since the run's start; time_base
// "simulated"). The message sequence is the DDS writer's sequence number (run) or a count per
// channel from 1 (sim). Empty channels stay in the file: rfdi sim has no heartbeats, injections
// or acknowledgements; a realtime run's recorder does not subscribe to rfdi/supervisor/status
// (services/recorder/main.cc says why).
#pragma once

#include <array>
#include <cstdint>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <map>
#include <memory>
#include <string>

#include "common/config/rfdi_config.pb.h"
#include "common/config/system_params.h"
#include "common/record/mcap_reader.h"
#include "common/record/mcap_writer.h"
#include "idl/rfdiPubSubTypes.h"

namespace rfdi::record {

// The channels, by id. Every recording has all of them.
enum class Channel : uint16_t {
  kState = 1,
  kTruth,
  kInject,
  kInjected,
  kTorque,
  kResidual,
  kDetection,
  kSignature,
  kDiagnosis,
  kAccommodation,
  kStatus,
  kAlert,
  kAck,
  kHealth,
};
inline constexpr size_t kChannels = 14;

// The topic, its type and who publishes it, of each channel (index id - 1).
struct ChannelSpec {
  Channel id;
  const char* topic;
  const char* type;  // the IDL type's scoped name: the schema's name
  const char* owner;
};
[[nodiscard]] const std::array<ChannelSpec, kChannels>& channel_specs();
[[nodiscard]] const ChannelSpec& spec(Channel c);

// The message type of each channel and its generated PubSubType.
template <typename M>
struct Topic;
#define RFDI_RECORD_TOPIC(M, C)                     \
  template <>                                       \
  struct Topic<msg::M> {                            \
    using PubSub = msg::M##PubSubType;              \
    static constexpr Channel kChannel = Channel::C; \
  }
RFDI_RECORD_TOPIC(JointState, kState);
RFDI_RECORD_TOPIC(PlantTruth, kTruth);
RFDI_RECORD_TOPIC(FaultInjection, kInject);
RFDI_RECORD_TOPIC(InjectionResult, kInjected);
RFDI_RECORD_TOPIC(TorqueCommand, kTorque);
RFDI_RECORD_TOPIC(Residual, kResidual);
RFDI_RECORD_TOPIC(FaultDetection, kDetection);
RFDI_RECORD_TOPIC(FaultSignature, kSignature);
RFDI_RECORD_TOPIC(FaultDiagnosis, kDiagnosis);
RFDI_RECORD_TOPIC(AccommodationCommand, kAccommodation);
RFDI_RECORD_TOPIC(SupervisorStatus, kStatus);
RFDI_RECORD_TOPIC(Alert, kAlert);
RFDI_RECORD_TOPIC(AlertAck, kAck);
RFDI_RECORD_TOPIC(Heartbeat, kHealth);
#undef RFDI_RECORD_TOPIC

// The text of idl/rfdi.idl, as built in (every schema's data).
[[nodiscard]] const char* idl_text();
// "0.1.0", and the commit the binary was built from ("abc123def456", "-dirty" if the tree had
// changes; "unknown" outside a git checkout).
[[nodiscard]] const char* rfdi_version();
[[nodiscard]] const char* rfdi_commit();

// What a recording says about its run, beside the messages.
struct RunInfo {
  std::string mode;         // sim, lockstep, realtime
  std::string time_base;    // "simulated" or "wall" (see above)
  std::string config_text;  // the layered configuration, as rfdi run writes config.pbtxt
  std::map<std::string, std::string> values;  // more metadata: scenario, seed, steps, dt, ...
  uint64_t log_ns = 0;  // the log time of the configuration attachment (the run's start)
};

// The layered configuration as text, as rfdi run writes RUN_DIR/config.pbtxt, headed by a comment
// naming `who` wrote it.
[[nodiscard]] std::string config_text(const config::Config& merged, const std::string& who);

// The RunInfo of a run of `p`: its scenario, seed, steps, dt, duration and joint count as values.
[[nodiscard]] RunInfo run_info(const SystemParams& p, const std::string& mode,
                               const std::string& time_base, const std::string& config_text,
                               uint64_t log_ns);

// Writes one recording. Samples are serialized (into one reused buffer) only here: a run that
// does not record pays nothing. Not thread-safe. Throws mcap::McapError on a write error; after
// one, write() does nothing (the file stays readable up to its last whole chunk).
class Writer {
 public:
  // Opens `path` (mcap_writer.h: written in place) and writes the schemas, channels,
  // configuration and metadata.
  Writer(const std::string& path, const RunInfo& run, mcap::WriterOptions options = {});
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // One sample of M's channel, with its times (ns) and sequence number.
  template <typename M>
  void write(const M& m, uint64_t publish_ns, uint64_t log_ns, uint32_t sequence) {
    write_payload(Topic<M>::kChannel, const_cast<M*>(&m), publish_ns, log_ns, sequence);
  }
  // A sample as DDS delivered it: its source timestamp, reception time and writer sequence.
  template <typename M>
  void write(const M& m, const eprosima::fastdds::dds::SampleInfo& info) {
    write(m, ns(info.source_timestamp), ns(info.reception_timestamp),
          info.sample_identity.sequence_number().low);
  }

  // The report (JSON text) as an attachment, then the summary and the footer. Throws.
  void finish(const std::string& report_json, uint64_t log_ns);

  [[nodiscard]] const mcap::WriterStats& stats() const { return w_.stats(); }
  // Samples that could not be serialized (none expected: every type is bounded).
  [[nodiscard]] uint64_t unserializable() const { return unserializable_; }
  [[nodiscard]] const std::string& path() const { return w_.path(); }

  static uint64_t ns(const eprosima::fastrtps::rtps::Time_t& t) {
    const int64_t v = t.to_ns();
    return v > 0 ? static_cast<uint64_t>(v) : 0;
  }

 private:
  void write_payload(Channel c, void* m, uint64_t publish_ns, uint64_t log_ns, uint32_t sequence);

  mcap::Writer w_;
  std::array<std::unique_ptr<eprosima::fastdds::dds::TopicDataType>, kChannels> types_;
  eprosima::fastrtps::rtps::SerializedPayload_t payload_;
  uint64_t unserializable_ = 0;
};

// Decodes a recorded sample of M's type (its CDR bytes, as the generated code reads them).
// False if the bytes do not decode.
template <typename M>
[[nodiscard]] bool decode(const mcap::MessageView& v, M& out) {
  typename Topic<M>::PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(v.size));
  std::copy(v.data, v.data + v.size, payload.data);
  payload.length = static_cast<uint32_t>(v.size);
  try {
    return type.deserialize(&payload, &out);
  } catch (const std::exception&) {
    return false;
  }
}

// The channel of a scanned recording whose topic is `c`'s, or nullptr (not an rfdi recording).
[[nodiscard]] const mcap::ChannelInfo* find_channel(const mcap::Scan& s, Channel c);

}  // namespace rfdi::record
