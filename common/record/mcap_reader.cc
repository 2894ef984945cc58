#include "common/record/mcap_reader.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <set>
#include <tuple>

namespace rfdi::mcap {
namespace {

std::map<std::string, std::string> string_map(Cursor c) {
  std::map<std::string, std::string> m;
  while (!c.done()) {
    std::string k = c.str();
    m[std::move(k)] = c.str();
  }
  return m;
}

std::string at(uint64_t offset) { return " at offset " + std::to_string(offset); }

// A Schema or Channel record's fields (McapError if the record is shorter than them).
SchemaInfo read_schema(Cursor& c) {
  SchemaInfo x;
  x.id = c.u16();
  x.name = c.str();
  x.encoding = c.str();
  x.data = c.str();
  return x;
}

ChannelInfo read_channel(Cursor& c) {
  ChannelInfo x;
  x.id = c.u16();
  x.schema_id = c.u16();
  x.topic = c.str();
  x.message_encoding = c.str();
  x.metadata = string_map(c.sub());
  return x;
}

// Throws McapError unless every record of a chunk is whole inside it and as long as its fields:
// checked before any is read, so that a chunk is read whole or not at all. (Without a CRC, a
// record damaged late in a chunk would otherwise leave the messages before it handed over and
// counted, from a chunk the scan stops at.)
void check_chunk_records(const uint8_t* r, size_t n) {
  Cursor rc(r, n);
  while (!rc.done()) {
    const uint8_t op = rc.u8();
    const uint64_t len = rc.u64();
    Cursor inner(reinterpret_cast<const uint8_t*>(rc.span(len).data()), static_cast<size_t>(len));
    if (op == static_cast<uint8_t>(Op::kSchema)) {
      (void)read_schema(inner);
    } else if (op == static_cast<uint8_t>(Op::kChannel)) {
      (void)read_channel(inner);
    } else if (op == static_cast<uint8_t>(Op::kMessage)) {
      (void)inner.span(kMessageFixed);
    }
  }
}

// The record of `list` (in file order, as the scan lists them) at `offset`, or its end().
template <typename List>
auto find_at(const List& list, uint64_t offset) {
  const auto it = std::lower_bound(list.begin(), list.end(), offset,
                                   [](const auto& x, uint64_t o) { return x.offset < o; });
  return it != list.end() && it->offset == offset ? it : list.end();
}

// One scan: the data section from the start, then (if the file is whole) the summary.
class Scanner {
 public:
  Scanner(const uint8_t* p, size_t n, const MessageSink& sink) : p_(p), n_(n), sink_(sink) {
    s_.size = n;
  }

  Scan run() {
    if (n_ < sizeof kMagic || std::memcmp(p_, kMagic, sizeof kMagic) != 0) {
      throw McapError("not an MCAP file (no MCAP magic at its start)");
    }
    uint64_t pos = sizeof kMagic;
    s_.read_to = pos;
    bool header = false;
    while (true) {
      uint8_t op = 0;
      Cursor c(nullptr, 0);
      if (!record(pos, op, c)) break;
      if (!header && op != static_cast<uint8_t>(Op::kHeader)) {
        throw McapError("not an MCAP file (its first record is a " + std::string(op_name(op)) +
                        ", not a Header)");
      }
      header = true;
      try {
        if (!data_record(pos, op, c)) break;
      } catch (const McapError& e) {
        s_.stopped =
            std::string("a damaged ") + op_name(op) + " record" + at(pos) + ": " + e.what();
        break;
      }
      pos = s_.read_to;
      if (op == static_cast<uint8_t>(Op::kDataEnd)) {
        summary(pos);
        break;
      }
    }
    if (!header) throw McapError("not an MCAP file (no header)");
    return std::move(s_);
  }

 private:
  // The record at `pos`: false (and `stopped` set) if the bytes end before it does.
  bool record(uint64_t pos, uint8_t& op, Cursor& content) {
    if (pos == n_) {
      s_.stopped = "the file ends after " + std::to_string(s_.chunks.size()) + " chunks" + at(pos);
      return false;
    }
    if (n_ - pos < kRecordPrefix) {
      s_.stopped = "the file ends inside a record's opcode and length" + at(pos);
      return false;
    }
    Cursor c(p_ + pos, kRecordPrefix);
    op = c.u8();
    const uint64_t len = c.u64();
    if (len > n_ - pos - kRecordPrefix) {
      s_.stopped = "the file ends " + std::to_string(n_ - pos - kRecordPrefix) + " bytes into a " +
                   op_name(op) + " record of " + std::to_string(len + kRecordPrefix) + " bytes" +
                   at(pos);
      return false;
    }
    content = Cursor(p_ + pos + kRecordPrefix, static_cast<size_t>(len));
    return true;
  }

  // One record of the data section; false if the scan must stop there (`stopped` says why).
  bool data_record(uint64_t pos, uint8_t op, Cursor& c) {
    const uint64_t end = pos + kRecordPrefix + c.left();
    switch (static_cast<Op>(op)) {
      case Op::kHeader: {
        // Both fields read before either is kept: a damaged record changes nothing.
        std::string profile = c.str();
        std::string library = c.str();
        if (pos != sizeof kMagic) {
          problem("a Header record after the first" + at(pos));  // not taken
          break;
        }
        s_.profile = std::move(profile);
        s_.library = std::move(library);
        break;
      }
      case Op::kSchema:
        schema(c, data_schemas_);
        break;
      case Op::kChannel:
        channel(c, data_channels_);
        break;
      case Op::kMessage:
        message(c, nullptr);
        break;
      case Op::kChunk:
        if (!chunk(pos, end, c)) return false;
        break;
      case Op::kMessageIndex:
        message_index(pos, c);
        break;
      case Op::kAttachment: {
        AttachmentInfo a;
        a.offset = pos;
        a.log_ns = c.u64();
        a.create_ns = c.u64();
        a.name = c.str();
        a.media_type = c.str();
        a.data = std::string(c.span(c.u64()));
        const size_t covered = c.at();
        const uint32_t crc = c.u32();
        if (crc != 0 && crc != crc32(p_ + pos + kRecordPrefix, covered)) {
          s_.stopped = "attachment " + a.name + at(pos) + ": CRC mismatch";
          return false;
        }
        s_.attachments.push_back(std::move(a));
        break;
      }
      case Op::kMetadata: {
        MetadataInfo m;
        m.offset = pos;
        m.name = c.str();
        m.values = string_map(c.sub());
        s_.metadata.push_back(std::move(m));
        break;
      }
      case Op::kDataEnd: {
        const uint32_t crc = c.u32();
        if (crc != 0 && crc != crc32(p_, static_cast<size_t>(pos))) {
          problem("the data section's CRC does not match its Data End record");
        }
        break;
      }
      case Op::kFooter:
      case Op::kChunkIndex:
      case Op::kAttachmentIndex:
      case Op::kStatistics:
      case Op::kMetadataIndex:
      case Op::kSummaryOffset:
        problem(std::string("a ") + op_name(op) + " record in the data section" + at(pos));
        break;
      default:
        break;  // private or future records: skipped, as the specification asks
    }
    s_.read_to = end;
    return true;
  }

  void schema(Cursor& c, std::map<uint16_t, SchemaInfo>& into) {
    SchemaInfo x = read_schema(c);
    if (x.id == 0) return;  // invalid: ignored (the specification)
    s_.schemas[x.id] = x;
    into[x.id] = std::move(x);
  }

  void channel(Cursor& c, std::map<uint16_t, ChannelInfo>& into) {
    ChannelInfo x = read_channel(c);
    if (x.schema_id != 0 && s_.schemas.count(x.schema_id) == 0) {
      problem("channel " + x.topic + " refers to schema " + std::to_string(x.schema_id) +
              ", not defined before it");
    }
    s_.counts.emplace(x.id, 0);
    s_.channels[x.id] = x;
    into[x.id] = std::move(x);
  }

  // A message (in a chunk: `in_chunk` counts it there).
  void message(Cursor& c, ChunkInfo* in_chunk) {
    MessageView m;
    m.channel = c.u16();
    m.sequence = c.u32();
    m.log_ns = c.u64();
    m.publish_ns = c.u64();
    m.size = c.left();
    m.data = reinterpret_cast<const uint8_t*>(c.span(m.size).data());
    if (s_.channels.count(m.channel) == 0) {
      problem("a message on channel " + std::to_string(m.channel) + ", not defined before it");
    }
    if (s_.messages == 0) {
      s_.start_ns = s_.end_ns = m.log_ns;
    } else {
      s_.start_ns = std::min(s_.start_ns, m.log_ns);
      s_.end_ns = std::max(s_.end_ns, m.log_ns);
    }
    ++s_.messages;
    ++s_.counts[m.channel];
    if (in_chunk != nullptr) ++in_chunk->messages;
    if (sink_) sink_(m);
  }

  bool chunk(uint64_t pos, uint64_t end, Cursor& c) {
    ChunkInfo ci;
    ci.offset = pos;
    ci.length = end - pos;
    ci.start_ns = c.u64();
    ci.end_ns = c.u64();
    const uint64_t uncompressed = c.u64();
    const uint32_t crc = c.u32();
    const std::string compression = c.str();
    const uint64_t size = c.u64();
    const std::string_view records = c.span(size);
    const std::string n = "chunk " + std::to_string(s_.chunks.size() + 1) + at(pos);
    if (!compression.empty()) {
      s_.stopped = n + " is compressed (" + compression + "): not read";
      return false;
    }
    const auto* r = reinterpret_cast<const uint8_t*>(records.data());
    if (crc != 0 && crc != crc32(r, records.size())) {
      s_.stopped = n + ": CRC mismatch";
      return false;
    }
    // The records, each whole inside the chunk (all checked first: none is read otherwise). Only
    // then its problems: of a chunk not read, the scan says why it stopped there.
    check_chunk_records(r, records.size());
    if (uncompressed != size) problem(n + ": uncompressed_size is not its records' size");
    chunk_messages_.clear();
    chunk_counts_.clear();
    Cursor rc(r, records.size());
    uint64_t first = 0, last = 0;
    while (!rc.done()) {
      const size_t rec_at = rc.at();
      const uint8_t op = rc.u8();
      const uint64_t len = rc.u64();
      Cursor inner(reinterpret_cast<const uint8_t*>(rc.span(len).data()), static_cast<size_t>(len));
      if (op == static_cast<uint8_t>(Op::kSchema)) {
        schema(inner, data_schemas_);
      } else if (op == static_cast<uint8_t>(Op::kChannel)) {
        channel(inner, data_channels_);
      } else if (op == static_cast<uint8_t>(Op::kMessage)) {
        Cursor peek = inner;
        const uint16_t ch = peek.u16();
        peek.u32();
        const uint64_t log = peek.u64();
        chunk_messages_[rec_at] = {ch, log};
        ++chunk_counts_[ch];
        first = ci.messages == 0 ? log : std::min(first, log);
        last = ci.messages == 0 ? log : std::max(last, log);
        message(inner, &ci);
      }
    }
    if (ci.messages > 0 && (first != ci.start_ns || last != ci.end_ns)) {
      problem(n + ": its time span is not its messages'");
    }
    s_.chunks.push_back(ci);
    index_seen_.emplace_back();
    return true;
  }

  // A message index must follow its chunk and point at that chunk's messages of its channel.
  void message_index(uint64_t pos, Cursor& c) {
    const uint16_t ch = c.u16();
    Cursor e = c.sub();
    if (s_.chunks.empty()) return problem("a message index before any chunk" + at(pos));
    index_seen_.back()[ch] = pos;
    uint64_t n = 0;
    while (!e.done()) {
      const uint64_t log = e.u64();
      const uint64_t off = e.u64();
      const auto it = chunk_messages_.find(off);
      if (it == chunk_messages_.end() || it->second.first != ch || it->second.second != log) {
        return problem("message index" + at(pos) + " (channel " + std::to_string(ch) +
                       ") points at no message of its channel and time");
      }
      ++n;
    }
    const auto it = chunk_counts_.find(ch);
    const uint64_t want = it == chunk_counts_.end() ? 0 : it->second;
    if (n != want) {
      problem("message index" + at(pos) + " lists " + std::to_string(n) + " of " +
              std::to_string(want) + " messages of channel " + std::to_string(ch));
    }
  }

  // The summary and summary offset sections, then the footer and the closing magic.
  void summary(uint64_t pos) {
    const uint64_t summary_start = pos;
    std::vector<std::pair<uint8_t, uint64_t>> order;  // opcode and offset of every record
    std::map<uint16_t, SchemaInfo> schemas;
    std::map<uint16_t, ChannelInfo> channels;
    std::vector<std::tuple<uint8_t, uint64_t, uint64_t>> offsets;
    std::set<uint64_t> chunk_indexed, attachment_indexed, metadata_indexed;
    bool statistics = false;
    try {
      for (;;) {
        uint8_t op = 0;
        Cursor c(nullptr, 0);
        if (!record(pos, op, c)) return;
        const uint64_t end = pos + kRecordPrefix + c.left();
        order.emplace_back(op, pos);
        switch (static_cast<Op>(op)) {
          case Op::kSchema:
            schema(c, schemas);
            break;
          case Op::kChannel:
            channel(c, channels);
            break;
          case Op::kStatistics:
            statistics = true;
            check_statistics(c);
            break;
          case Op::kChunkIndex:
            chunk_indexed.insert(check_chunk_index(c));
            break;
          case Op::kAttachmentIndex:
            attachment_indexed.insert(check_attachment_index(c));
            break;
          case Op::kMetadataIndex:
            metadata_indexed.insert(check_metadata_index(c));
            break;
          case Op::kSummaryOffset: {
            const uint8_t g = c.u8();
            const uint64_t start = c.u64();
            offsets.emplace_back(g, start, c.u64());
            break;
          }
          case Op::kFooter:
            s_.read_to = end;
            footer(pos, c, summary_start, order, offsets);
            break;
          default:
            break;
        }
        if (op == static_cast<uint8_t>(Op::kFooter)) break;
        s_.read_to = end;
        pos = end;
      }
    } catch (const McapError& e) {
      s_.stopped = "a damaged summary record" + at(pos) + ": " + e.what();
      return;
    }
    s_.summary = order.size() > 1;
    if (!s_.summary) return;
    if (schemas.size() != data_schemas_.size())
      problem("the summary lacks schemas of the data section");
    for (const auto& [id, ch] : data_channels_) {
      const auto it = channels.find(id);
      if (it == channels.end() || it->second.topic != ch.topic ||
          it->second.schema_id != ch.schema_id) {
        problem("channel " + ch.topic + " is not repeated as it is in the summary");
      }
    }
    if (!statistics) problem("no statistics in the summary");
    if (chunk_indexed.size() != s_.chunks.size()) problem("not every chunk has a chunk index");
    if (attachment_indexed.size() != s_.attachments.size())
      problem("not every attachment is indexed");
    if (metadata_indexed.size() != s_.metadata.size())
      problem("not every metadata record is indexed");
  }

  void check_statistics(Cursor& c) {
    const uint64_t messages = c.u64();
    const uint16_t schemas = c.u16();
    const uint32_t channels = c.u32();
    const uint32_t attachments = c.u32();
    const uint32_t metadata = c.u32();
    const uint32_t chunks = c.u32();
    const uint64_t start = c.u64();
    const uint64_t end = c.u64();
    Cursor m = c.sub();
    std::map<uint16_t, uint64_t> counts;
    while (!m.done()) {
      const uint16_t ch = m.u16();
      counts[ch] = m.u64();
    }
    if (messages != s_.messages) problem("statistics: message_count is not the messages read");
    if (schemas != data_schemas_.size() || channels != data_channels_.size()) {
      problem("statistics: schema or channel count is not the file's");
    }
    if (attachments != s_.attachments.size() || metadata != s_.metadata.size()) {
      problem("statistics: attachment or metadata count is not the file's");
    }
    if (chunks != s_.chunks.size()) problem("statistics: chunk_count is not the chunks read");
    if (start != s_.start_ns || end != s_.end_ns)
      problem("statistics: time span is not the messages'");
    for (const auto& [ch, n] : counts) {
      const auto it = s_.counts.find(ch);
      if ((it == s_.counts.end() ? 0 : it->second) != n) {
        problem("statistics: the message count of channel " + std::to_string(ch) +
                " is not the messages read");
      }
    }
  }

  uint64_t check_chunk_index(Cursor& c) {
    const uint64_t start = c.u64(), end = c.u64(), offset = c.u64(), length = c.u64();
    Cursor m = c.sub();
    std::map<uint16_t, uint64_t> index_offsets;
    while (!m.done()) {
      const uint16_t ch = m.u16();
      index_offsets[ch] = m.u64();
    }
    c.u64();  // message_index_length
    const std::string compression = c.str();
    const auto it = find_at(s_.chunks, offset);
    if (it == s_.chunks.end()) {
      problem("a chunk index points at no chunk" + at(offset));
      return offset;
    }
    const ChunkInfo& ch = *it;
    const auto i = static_cast<size_t>(it - s_.chunks.begin());
    if (ch.length != length || ch.start_ns != start || ch.end_ns != end || !compression.empty()) {
      problem("the chunk index of the chunk" + at(offset) + " does not describe it");
    }
    if (index_offsets != index_seen_[i]) {
      problem("the chunk index of the chunk" + at(offset) + " does not locate its message indexes");
    }
    return offset;
  }

  uint64_t check_attachment_index(Cursor& c) {
    const uint64_t offset = c.u64();
    c.u64();
    c.u64();
    c.u64();
    const uint64_t size = c.u64();
    const std::string name = c.str();
    const auto a = find_at(s_.attachments, offset);
    if (a != s_.attachments.end() && a->name == name && a->data.size() == size) return offset;
    problem("attachment index " + name + " points at no such attachment");
    return offset;
  }

  uint64_t check_metadata_index(Cursor& c) {
    const uint64_t offset = c.u64();
    c.u64();
    const std::string name = c.str();
    const auto m = find_at(s_.metadata, offset);
    if (m != s_.metadata.end() && m->name == name) return offset;
    problem("metadata index " + name + " points at no such metadata record");
    return offset;
  }

  void footer(uint64_t pos, Cursor& c, uint64_t summary_start,
              const std::vector<std::pair<uint8_t, uint64_t>>& order,
              const std::vector<std::tuple<uint8_t, uint64_t, uint64_t>>& offsets) {
    const uint64_t start = c.u64();
    const uint64_t offset_start = c.u64();
    const uint32_t crc = c.u32();
    const bool has_summary = order.size() > 1;
    if (start != (has_summary ? summary_start : 0))
      problem("footer: summary_start is not the summary's");
    uint64_t first_offset = 0;
    for (const auto& [op, at_] : order) {
      if (op == static_cast<uint8_t>(Op::kSummaryOffset)) {
        first_offset = at_;
        break;
      }
    }
    if (offset_start != first_offset)
      problem("footer: summary_offset_start is not the summary offsets'");
    // From where the summary is, not where the footer says it is (a damaged footer may point
    // anywhere).
    const uint64_t crc_from = has_summary ? summary_start : pos;
    if (crc != 0 &&
        crc != crc32(p_ + crc_from, static_cast<size_t>(pos + kRecordPrefix + 16 - crc_from))) {
      problem("footer: the summary's CRC does not match");
    }
    // Each summary offset names a whole group: every record of its opcode, and nothing else.
    // The groups are measured in one pass (as many summary offsets as records may ask).
    struct Group {
      uint64_t records = 0, first = 0, last = 0, bytes = 0;
    };
    std::map<uint8_t, Group> groups;
    for (size_t i = 0; i < order.size(); ++i) {
      const auto& [op, at_] = order[i];
      Group& g = groups[op];
      if (g.records++ == 0) g.first = at_;
      g.last = at_;
      g.bytes += (i + 1 < order.size() ? order[i + 1].second : pos) - at_;
    }
    for (const auto& [g, gstart, glen] : offsets) {
      const auto it = groups.find(g);
      const bool covered = it != groups.end() && it->second.first >= gstart &&
                           it->second.last - gstart < glen && it->second.bytes == glen;
      if (!covered) {
        problem(std::string("summary offset of the ") + op_name(g) + " group does not cover it");
      }
    }
    const uint64_t after = pos + kRecordPrefix + kFooterContent;
    if (n_ - after < sizeof kMagic || std::memcmp(p_ + after, kMagic, sizeof kMagic) != 0) {
      s_.stopped = "no closing magic after the footer";
      return;
    }
    s_.read_to = after + sizeof kMagic;
    s_.complete = true;
    if (s_.read_to != n_)
      problem(std::to_string(n_ - s_.read_to) + " bytes after the closing magic");
  }

  void problem(const std::string& p) { s_.problems.push_back(p); }

  const uint8_t* p_;
  size_t n_;
  const MessageSink& sink_;
  Scan s_;
  std::map<uint16_t, SchemaInfo> data_schemas_;
  std::map<uint16_t, ChannelInfo> data_channels_;
  std::map<uint64_t, std::pair<uint16_t, uint64_t>> chunk_messages_;  // offset: channel, log time
  std::map<uint16_t, uint64_t> chunk_counts_;             // the chunk's messages per channel
  std::vector<std::map<uint16_t, uint64_t>> index_seen_;  // per chunk: channel, index offset
};

}  // namespace

Scan scan(const uint8_t* data, size_t size, const MessageSink& on_message) {
  return Scanner(data, size, on_message).run();
}

Scan scan_file(const std::string& path, const MessageSink& on_message) {
  // Mapped, not read: an hour of a realtime run is gigabytes, and the scan touches each byte
  // once (the messages handed over point into the mapping while the scan runs).
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw McapError(path + ": cannot read: " + std::strerror(errno));
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    close(fd);
    throw McapError(path + ": not a regular file");
  }
  const auto size = static_cast<size_t>(st.st_size);
  void* map = size == 0 ? nullptr : mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  close(fd);
  if (map == MAP_FAILED) throw McapError(path + ": cannot map: " + std::strerror(errno));
  try {
    Scan s = scan(static_cast<const uint8_t*>(map), size, on_message);
    if (map != nullptr) munmap(map, size);
    return s;
  } catch (const McapError& e) {
    if (map != nullptr) munmap(map, size);
    throw McapError(path + ": " + e.what());
  }
}

}  // namespace rfdi::mcap
