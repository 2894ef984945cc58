#include "common/record/mcap_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

namespace rfdi::mcap {
namespace {

std::vector<uint8_t> copy_of(const Bytes& b) { return {b.data(), b.data() + b.size()}; }

void string_map(Bytes& b, const Writer::StringMap& m) {
  const size_t len = b.begin_length();
  for (const auto& [k, v] : m) {
    b.str(k);
    b.str(v);
  }
  b.end_length(len);
}

}  // namespace

Writer::Writer(const std::string& path, WriterOptions options)
    : path_(path), o_(std::move(options)) {
  fd_ = open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOCTTY, 0666);
  if (fd_ < 0) throw McapError(path_ + ": cannot write: " + std::strerror(errno));
  chunk_.reserve(o_.chunk_bytes + 4096);
  index_.resize(1);
  channel_counts_.resize(1);
  put(kMagic, sizeof kMagic);
  Bytes h;
  const size_t r = h.begin(Op::kHeader);
  h.str(o_.profile);
  h.str(o_.library);
  h.end(r);
  put(h);
}

Writer::~Writer() {
  if (fd_ < 0) return;
  if (!failed_) {
    try {
      finish();
      return;
    } catch (const McapError&) {
      // finish() closed what it could; the caller that wanted the error called finish() itself.
    }
  }
  if (fd_ >= 0) close(fd_);
}

void Writer::fail(const std::string& what) {
  const int err = errno;
  failed_ = true;
  throw McapError(path_ + ": " + what + ": " + std::strerror(err));
}

void Writer::put(const void* p, size_t n) {
  if (o_.crc) data_crc_ = crc32_final(crc32_update(data_crc_ ^ kCrcInit, p, n));
  put_raw(p, n);
}

void Writer::put_raw(const void* p, size_t n) {
  const auto* b = static_cast<const uint8_t*>(p);
  while (n > 0) {
    const ssize_t w = ::write(fd_, b, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) fail("write failed");
    b += w;
    n -= static_cast<size_t>(w);
    offset_ += static_cast<uint64_t>(w);
    stats_.bytes = offset_;
  }
}

uint16_t Writer::add_schema(const std::string& name, const std::string& encoding,
                            const std::string& data) {
  if (failed_ || fd_ < 0) throw McapError(path_ + ": the recording is closed");
  if (schemas_ == UINT16_MAX) throw McapError(path_ + ": too many schemas");
  const uint16_t id = ++schemas_;
  Bytes b;
  const size_t r = b.begin(Op::kSchema);
  b.u16(id);
  b.str(name);
  b.str(encoding);
  b.str(data);  // uint32 length-prefixed bytes
  b.end(r);
  put(b);
  schema_records_.push_back(copy_of(b));
  return id;
}

uint16_t Writer::add_channel(uint16_t schema_id, const std::string& topic,
                             const std::string& message_encoding, const StringMap& metadata) {
  if (failed_ || fd_ < 0) throw McapError(path_ + ": the recording is closed");
  if (schema_id > schemas_) throw McapError(path_ + ": channel " + topic + " names no schema");
  if (index_.size() > UINT16_MAX) throw McapError(path_ + ": too many channels");
  // Ids from 1: the index vectors are indexed by id, slot 0 unused.
  const auto id = static_cast<uint16_t>(index_.size());
  Bytes b;
  const size_t r = b.begin(Op::kChannel);
  b.u16(id);
  b.u16(schema_id);
  b.str(topic);
  b.str(message_encoding);
  string_map(b, metadata);
  b.end(r);
  put(b);
  channel_records_.push_back(copy_of(b));
  index_.emplace_back().reserve(1024);
  channel_counts_.push_back(0);
  return id;
}

void Writer::write(uint16_t channel, uint32_t sequence, uint64_t log_ns, uint64_t publish_ns,
                   const void* data, size_t size) {
  if (failed_ || fd_ < 0) return;
  if (channel == 0 || channel >= index_.size()) {
    throw McapError(path_ + ": a message on channel " + std::to_string(channel) +
                    ", which was never added");
  }
  // A chunk spans less than chunk_ns of log time: one this message would stretch to it is
  // written first (log times need not come in order: several readers drained in turn).
  if (chunk_.size() > 0 &&
      std::max(chunk_end_ns_, log_ns) - std::min(chunk_start_ns_, log_ns) >= o_.chunk_ns) {
    flush_chunk();
  }
  const uint64_t offset = chunk_.size();
  const size_t r = chunk_.begin(Op::kMessage);
  chunk_.u16(channel);
  chunk_.u32(sequence);
  chunk_.u64(log_ns);
  chunk_.u64(publish_ns);
  chunk_.raw(data, size);
  chunk_.end(r);
  index_[channel].push_back({log_ns, offset});
  if (offset == 0) {
    chunk_start_ns_ = chunk_end_ns_ = log_ns;
  } else {
    chunk_start_ns_ = std::min(chunk_start_ns_, log_ns);
    chunk_end_ns_ = std::max(chunk_end_ns_, log_ns);
  }
  if (stats_.messages == 0) {
    start_ns_ = end_ns_ = log_ns;
  } else {
    start_ns_ = std::min(start_ns_, log_ns);
    end_ns_ = std::max(end_ns_, log_ns);
  }
  ++stats_.messages;
  ++channel_counts_[channel];
  if (chunk_.size() >= o_.chunk_bytes) flush_chunk();
}

void Writer::flush_chunk() {
  if (failed_ || fd_ < 0 || chunk_.size() == 0) return;
  const auto t0 = std::chrono::steady_clock::now();
  ChunkIndex ci{};
  ci.start_ns = chunk_start_ns_;
  ci.end_ns = chunk_end_ns_;
  ci.offset = offset_;
  ci.size = chunk_.size();
  scratch_.clear();
  const size_t r = scratch_.begin(Op::kChunk);
  scratch_.u64(chunk_start_ns_);
  scratch_.u64(chunk_end_ns_);
  scratch_.u64(chunk_.size());  // uncompressed_size
  const uint32_t records_crc = o_.crc ? crc32(chunk_.data(), chunk_.size()) : 0;
  scratch_.u32(records_crc);
  scratch_.str("");             // no compression
  scratch_.u64(chunk_.size());  // the records' length prefix
  // The prefix's length counts the records that follow it.
  scratch_.put_u64(r + 1, scratch_.size() - kRecordPrefix + chunk_.size());
  ci.length = scratch_.size() + chunk_.size();
  put(scratch_);
  // The records are read once: their CRC is the chunk's, and joins the data section's.
  if (o_.crc) data_crc_ = crc32_combine(data_crc_, records_crc, chunk_.size());
  put_raw(chunk_.data(), chunk_.size());
  // One Message Index per channel with messages in the chunk, right after it, by channel id.
  scratch_.clear();
  const uint64_t index_start = offset_;
  for (size_t ch = 1; ch < index_.size(); ++ch) {
    auto& entries = index_[ch];
    if (entries.empty()) continue;
    ci.index_offsets.emplace_back(static_cast<uint16_t>(ch), index_start + scratch_.size());
    const size_t m = scratch_.begin(Op::kMessageIndex);
    scratch_.u16(static_cast<uint16_t>(ch));
    const size_t len = scratch_.begin_length();
    for (const auto& e : entries) {
      scratch_.u64(e.log_ns);
      scratch_.u64(e.offset);
    }
    scratch_.end_length(len);
    scratch_.end(m);
    entries.clear();
  }
  ci.index_length = scratch_.size();
  put(scratch_);
  chunk_.clear();
  chunk_indexes_.push_back(std::move(ci));
  ++stats_.chunks;
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stats_.chunk_write_s += dt;
  stats_.chunk_write_max_s = std::max(stats_.chunk_write_max_s, dt);
}

void Writer::add_metadata(const std::string& name, const StringMap& values) {
  if (failed_ || fd_ < 0) throw McapError(path_ + ": the recording is closed");
  flush_chunk();
  Bytes b;
  const size_t r = b.begin(Op::kMetadata);
  b.str(name);
  string_map(b, values);
  b.end(r);
  const uint64_t at = offset_;
  put(b);
  Bytes x;
  const size_t ri = x.begin(Op::kMetadataIndex);
  x.u64(at);
  x.u64(b.size());
  x.str(name);
  x.end(ri);
  metadata_indexes_.push_back(copy_of(x));
}

void Writer::add_attachment(const std::string& name, const std::string& media_type, uint64_t log_ns,
                            uint64_t create_ns, const std::string& data) {
  if (failed_ || fd_ < 0) throw McapError(path_ + ": the recording is closed");
  flush_chunk();
  Bytes b;
  const size_t r = b.begin(Op::kAttachment);
  b.u64(log_ns);
  b.u64(create_ns);
  b.str(name);
  b.str(media_type);
  b.u64(data.size());
  b.raw(data.data(), data.size());
  // The CRC covers the record's fields before it (its content so far).
  b.u32(o_.crc ? crc32(b.data() + kRecordPrefix, b.size() - kRecordPrefix) : 0);
  b.end(r);
  const uint64_t at = offset_;
  put(b);
  Bytes x;
  const size_t ri = x.begin(Op::kAttachmentIndex);
  x.u64(at);
  x.u64(b.size());
  x.u64(log_ns);
  x.u64(create_ns);
  x.u64(data.size());
  x.str(name);
  x.str(media_type);
  x.end(ri);
  attachment_indexes_.push_back(copy_of(x));
}

void Writer::finish() {
  if (fd_ < 0) throw McapError(path_ + ": already finished");
  if (failed_) throw McapError(path_ + ": an earlier write failed");
  flush_chunk();
  {
    Bytes b;
    const size_t r = b.begin(Op::kDataEnd);
    b.u32(o_.crc ? data_crc_ : 0);  // every byte before this record
    b.end(r);
    put(b);
  }
  const uint64_t summary_start = offset_;
  Bytes& s = scratch_;
  s.clear();
  struct Group {
    Op op;
    uint64_t start, length;
  };
  std::vector<Group> groups;
  const auto group = [&](Op op, const auto& write_records) {
    const size_t from = s.size();
    write_records();
    if (s.size() > from) groups.push_back({op, summary_start + from, s.size() - from});
  };
  const auto records = [&](const std::vector<std::vector<uint8_t>>& v) {
    for (const auto& rec : v) s.raw(rec.data(), rec.size());
  };
  group(Op::kSchema, [&] { records(schema_records_); });
  group(Op::kChannel, [&] { records(channel_records_); });
  group(Op::kStatistics, [&] {
    const size_t r = s.begin(Op::kStatistics);
    s.u64(stats_.messages);
    s.u16(schemas_);
    s.u32(static_cast<uint32_t>(channel_records_.size()));
    s.u32(static_cast<uint32_t>(attachment_indexes_.size()));
    s.u32(static_cast<uint32_t>(metadata_indexes_.size()));
    s.u32(static_cast<uint32_t>(chunk_indexes_.size()));
    s.u64(start_ns_);
    s.u64(end_ns_);
    const size_t len = s.begin_length();
    for (size_t ch = 1; ch < channel_counts_.size(); ++ch) {
      s.u16(static_cast<uint16_t>(ch));
      s.u64(channel_counts_[ch]);
    }
    s.end_length(len);
    s.end(r);
  });
  group(Op::kChunkIndex, [&] {
    for (const auto& ci : chunk_indexes_) {
      const size_t r = s.begin(Op::kChunkIndex);
      s.u64(ci.start_ns);
      s.u64(ci.end_ns);
      s.u64(ci.offset);
      s.u64(ci.length);
      const size_t len = s.begin_length();
      for (const auto& [ch, at] : ci.index_offsets) {
        s.u16(ch);
        s.u64(at);
      }
      s.end_length(len);
      s.u64(ci.index_length);
      s.str("");
      s.u64(ci.size);  // compressed_size: stored as is
      s.u64(ci.size);
      s.end(r);
    }
  });
  group(Op::kAttachmentIndex, [&] { records(attachment_indexes_); });
  group(Op::kMetadataIndex, [&] { records(metadata_indexes_); });
  const uint64_t offsets_start = summary_start + s.size();
  for (const auto& g : groups) {
    const size_t r = s.begin(Op::kSummaryOffset);
    s.u8(static_cast<uint8_t>(g.op));
    s.u64(g.start);
    s.u64(g.length);
    s.end(r);
  }
  // The footer's CRC covers the summary, the summary offsets and the footer up to the CRC.
  const size_t r = s.begin(Op::kFooter);
  s.put_u64(r + 1, kFooterContent);
  s.u64(summary_start);
  s.u64(groups.empty() ? 0 : offsets_start);
  s.u32(o_.crc ? crc32(s.data(), s.size()) : 0);
  s.end(r);
  s.raw(kMagic, sizeof kMagic);
  put(s);
  // A regular file is synced: a finished recording survives a power loss too (a fifo or a
  // device cannot be, and need not).
  if (fsync(fd_) != 0 && errno != EINVAL && errno != EROFS) fail("sync failed");
  const int fd = fd_;
  fd_ = -1;
  if (close(fd) != 0) {
    failed_ = true;
    throw McapError(path_ + ": close failed: " + std::strerror(errno));
  }
}

}  // namespace rfdi::mcap
