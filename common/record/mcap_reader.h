// A small MCAP reader (mcap.h): reads a file from its start, record by record, as a file cut off
// by a killed recorder must be read. Everything before the first record that is not whole (or
// whose CRC does not match) is read; what follows is not, and the scan says where and why it
// stopped. A whole file (Data End, summary, footer, closing magic) is checked throughout against
// itself: the data section's, chunks', attachments' and summary's CRCs; every message index
// against the messages of its chunk; the summary's schemas, channels, statistics and indexes
// against what the data section holds; every summary offset against the group it names. What
// does not agree is listed in Scan::problems.
// Reads uncompressed chunks only (rfdi writes no other); a compressed chunk stops the scan.
// For `rfdi mcap-info`, the tests, and replay.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "common/record/mcap.h"

namespace rfdi::mcap {

struct SchemaInfo {
  uint16_t id = 0;
  std::string name, encoding, data;
};

struct ChannelInfo {
  uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
};

struct ChunkInfo {
  uint64_t offset = 0, length = 0;  // the Chunk record, prefix included
  uint64_t start_ns = 0, end_ns = 0;
  uint64_t messages = 0;
};

struct AttachmentInfo {
  uint64_t offset = 0;
  uint64_t log_ns = 0, create_ns = 0;
  std::string name, media_type, data;
};

struct MetadataInfo {
  uint64_t offset = 0;
  std::string name;
  std::map<std::string, std::string> values;
};

// A message as the scan hands it over: `data` points into the scanned bytes.
struct MessageView {
  uint16_t channel = 0;
  uint32_t sequence = 0;
  uint64_t log_ns = 0, publish_ns = 0;
  const uint8_t* data = nullptr;
  size_t size = 0;
};

struct Scan {
  std::string profile, library;  // the Header's
  std::map<uint16_t, SchemaInfo> schemas;
  std::map<uint16_t, ChannelInfo> channels;
  // What was read: messages per channel (every channel read has an entry), in all, their log
  // time span (0 if none), the whole chunks, attachments and metadata records.
  std::map<uint16_t, uint64_t> counts;
  uint64_t messages = 0, start_ns = 0, end_ns = 0;
  std::vector<ChunkInfo> chunks;
  std::vector<AttachmentInfo> attachments;
  std::vector<MetadataInfo> metadata;
  uint64_t size = 0;     // bytes scanned
  uint64_t read_to = 0;  // the end of the last record read: everything before it was read
  // The whole file was there: Data End, the summary, the footer and the closing magic.
  bool complete = false;
  bool summary = false;  // it had a summary section (statistics, chunk indexes...)
  // Why the scan stopped before the end of a whole file ("" when complete), e.g. "the file ends
  // 3952 bytes into a Chunk record of 1048698 bytes at offset 7341131".
  std::string stopped;
  std::vector<std::string> problems;  // inconsistencies (CRCs, indexes, summary): none expected
};

using MessageSink = std::function<void(const MessageView&)>;

// Scans `size` bytes of an MCAP file (all of it, or as much as there is). `on_message` sees every
// message of every whole chunk (and outside chunks), in file order, after the chunk's CRC
// matched. Throws McapError if the bytes do not start with the MCAP magic and a header.
[[nodiscard]] Scan scan(const uint8_t* data, size_t size, const MessageSink& on_message = {});
// The same of a file (a regular file, mapped into memory for the scan). Throws McapError (naming
// the path) if it cannot be read or is not MCAP.
[[nodiscard]] Scan scan_file(const std::string& path, const MessageSink& on_message = {});

}  // namespace rfdi::mcap
