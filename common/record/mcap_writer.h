// An MCAP writer (mcap.h), written from the format's public specification: messages in
// uncompressed chunks, each followed by its message indexes; a summary section (schemas,
// channels, statistics, chunk indexes, attachment and metadata indexes), summary offsets and the
// footer, so that indexed readers can seek.
//
// Written for a recorder that may be killed at any time:
//   - the magic and header are written at construction, each schema and channel (and each
//     metadata record and attachment) as it is added, outside any chunk, so they come before the
//     messages that need them;
//   - messages collect in memory; a chunk is written whole, with its message indexes, once it
//     holds chunk_bytes, or before a message that would make it span chunk_ns of log time (so
//     chunks of 1 s hold [0, 1) s, [1, 2) s, ...), or on flush_chunk(), in
//     write(2) calls with no user-space buffer behind them: a process killed afterwards loses
//     nothing of it (a machine that loses power may; nothing is fsync'd before finish()).
// So a file cut off anywhere holds every chunk written before the cut whole, and a reader that
// scans from the start (mcap_reader.h) reads it up to its last whole chunk.
//
// The path is opened as it is (created, or truncated: a recording is written in place, never
// through a temporary file, so that an interrupted run keeps what it recorded); a fifo or a
// device is written through (the writer never seeks).
// Not thread-safe. Errors throw McapError naming the path and the reason; after one, the writer
// writes nothing more (what is in the file stays readable up to its last whole chunk).
// Timestamps are nanoseconds since an epoch of the caller's choosing (mcap.h).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/record/mcap.h"

namespace rfdi::mcap {

struct WriterOptions {
  std::string profile;                // the Header's profile ("" : none of the registry's)
  std::string library;                // the Header's library: who wrote the file
  size_t chunk_bytes = 1 << 20;       // a chunk is written once its records reach this size
  uint64_t chunk_ns = 1'000'000'000;  // ... and never spans this much log time
  bool crc = true;  // chunk, attachment, data section and summary CRCs (0: not computed)
};

// What the writer has done, for the recorder's log and the figures (README "Recordings").
struct WriterStats {
  uint64_t messages = 0;
  uint64_t chunks = 0;
  uint64_t bytes = 0;          // written to the file so far
  double chunk_write_s = 0.0;  // total time in write(2) for chunks and their indexes
  double chunk_write_max_s = 0.0;
};

class Writer {
 public:
  using StringMap = std::map<std::string, std::string>;

  // Opens `path` and writes the magic and the header. Throws McapError.
  Writer(const std::string& path, WriterOptions options);
  // Finishes the file if finish() was not called (errors are swallowed: call finish()).
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Writes a Schema record; returns its id (1, 2, ...). `encoding` e.g. "omgidl".
  uint16_t add_schema(const std::string& name, const std::string& encoding,
                      const std::string& data);
  // Writes a Channel record; returns its id (0, 1, ...). `schema_id` 0: no schema.
  uint16_t add_channel(uint16_t schema_id, const std::string& topic,
                       const std::string& message_encoding, const StringMap& metadata = {});
  // Adds a message to the open chunk, writing the chunk first if it is full. `channel` must be an
  // id add_channel returned (McapError otherwise). No allocation once the chunk buffer and the
  // channel's index have grown to their working size.
  void write(uint16_t channel, uint32_t sequence, uint64_t log_ns, uint64_t publish_ns,
             const void* data, size_t size);
  // A Metadata record (name and string pairs). The open chunk is written first, so the file's
  // order is the order of the calls.
  void add_metadata(const std::string& name, const StringMap& values);
  // An Attachment record (the open chunk written first, likewise). create_ns 0: unknown.
  void add_attachment(const std::string& name, const std::string& media_type, uint64_t log_ns,
                      uint64_t create_ns, const std::string& data);
  // Writes the open chunk now (nothing if it is empty).
  void flush_chunk();
  // The open chunk, the Data End record, the summary, the summary offsets, the footer and the
  // closing magic; then the file is synced and closed. Throws McapError. Once only.
  void finish();

  [[nodiscard]] const WriterStats& stats() const { return stats_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] bool finished() const { return fd_ < 0; }

 private:
  struct IndexEntry {
    uint64_t log_ns;
    uint64_t offset;  // in the chunk's records
  };
  struct ChunkIndex {
    uint64_t start_ns, end_ns, offset, length;
    std::vector<std::pair<uint16_t, uint64_t>> index_offsets;  // channel, message index offset
    uint64_t index_length, size;
  };
  struct Located {
    uint64_t offset, length;
  };

  // Appends to the file and the data section's CRC (put_raw: to the file only); throws
  // McapError.
  void put(const void* p, size_t n);
  void put_raw(const void* p, size_t n);
  void put(const Bytes& b) { put(b.data(), b.size()); }
  void fail(const std::string& what);

  std::string path_;
  WriterOptions o_;
  int fd_ = -1;
  bool failed_ = false;
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;  // the CRC of every byte written so far (crc32 of nothing: 0)
  WriterStats stats_;

  // Every schema and channel as written (the summary repeats them).
  std::vector<std::vector<uint8_t>> schema_records_, channel_records_;
  uint16_t schemas_ = 0;
  // The open chunk: its records, its time span and each channel's index into it.
  Bytes chunk_;
  uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  std::vector<std::vector<IndexEntry>> index_;  // by channel id
  std::vector<uint64_t> channel_counts_;        // by channel id, the whole file
  uint64_t start_ns_ = 0, end_ns_ = 0;
  std::vector<ChunkIndex> chunk_indexes_;
  Bytes scratch_;  // chunk prefix, message indexes, summary
  std::vector<std::vector<uint8_t>> attachment_indexes_, metadata_indexes_;
};

}  // namespace rfdi::mcap
