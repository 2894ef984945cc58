// libFuzzer: the MCAP reader (common/record/mcap_reader.h) on any bytes as a recording, read as
// `rfdi mcap-info`, `rfdi replay` and `rfdi figures` read a file: scan_file maps the file and
// scans its bytes with scan(), here the input's, with a sink that takes every message handed over
// (as replay and figures do). Whatever the bytes:
//   - the scan refuses them (McapError, and nothing else) exactly when they do not start with
//     the MCAP magic and a whole Header record, judged here from the bytes;
//   - otherwise it read a whole file (complete, `stopped` empty) or says why it stopped;
//   - it read only the input, in order: every message handed over, every chunk, attachment and
//     metadata record it lists lies inside [magic, read_to), and read_to <= the input's size;
//   - its figures are the messages it handed over: their number, per channel, their log time
//     span, and each chunk's count of the messages inside its bytes;
//   - it reads the same bytes the same way twice, and, cut off where it stopped (read_to),
//     reads them as it did: what it read before a damaged or missing record does not depend on
//     what comes after it (a recorder killed mid-write leaves such a file).
// A failed check aborts (a crash to libFuzzer) after naming what broke. Time and memory are
// libFuzzer's to bound (deploy/fuzz.sh: -timeout, -rss_limit_mb). The samples' CDR bytes are
// the wire harness's (wire.cc); the seeds (corpus/mcap/) are make_mcap_corpus.cc's.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "common/record/mcap_reader.h"

namespace rfdi::mcap {
namespace {

void require(bool ok, const std::string& what) {
  if (ok) return;
  std::fprintf(stderr, "mcap scan breaks: %s\n", what.c_str());
  std::abort();
}

// A message as handed over: where its data lies in the input, and its header.
struct Seen {
  size_t at = 0, size = 0;
  uint16_t channel = 0;
  uint64_t log_ns = 0;
};

// The MCAP magic and one whole record after it, a Header: what the reader must accept.
bool starts_as_mcap(const uint8_t* p, size_t n) {
  if (n < sizeof kMagic + kRecordPrefix || std::memcmp(p, kMagic, sizeof kMagic) != 0) return false;
  if (p[sizeof kMagic] != static_cast<uint8_t>(Op::kHeader)) return false;
  uint64_t len = 0;
  for (int i = 0; i < 8; ++i) len |= static_cast<uint64_t>(p[sizeof kMagic + 1 + i]) << (8 * i);
  return len <= n - sizeof kMagic - kRecordPrefix;
}

// Everything a scan found that a second reading must find again.
std::string digest(const Scan& s) {
  std::string d = s.profile + '|' + s.library + '|' + std::to_string(s.messages) + ' ' +
                  std::to_string(s.start_ns) + ' ' + std::to_string(s.end_ns) + ' ' +
                  std::to_string(s.read_to) + ' ' + std::to_string(s.summary) + '|';
  for (const auto& [id, x] : s.schemas) d += std::to_string(id) + x.name + x.encoding + ' ';
  for (const auto& [id, x] : s.channels) d += std::to_string(id) + x.topic + ' ';
  for (const auto& [id, n] : s.counts) d += std::to_string(id) + ':' + std::to_string(n) + ' ';
  for (const auto& c : s.chunks)
    d += std::to_string(c.offset) + '+' + std::to_string(c.length) + ' ';
  for (const auto& a : s.attachments) d += std::to_string(a.offset) + a.name + ' ';
  for (const auto& m : s.metadata) d += std::to_string(m.offset) + m.name + ' ';
  for (const auto& p : s.problems) d += p + '|';
  return d;
}

// Each listed record lies inside what was read, after the one before it.
template <typename Records, typename Offset>
void in_order(const Records& records, const Scan& s, const char* what, Offset&& offset) {
  uint64_t last = 0;
  for (const auto& r : records) {
    const uint64_t at = offset(r);
    require(at >= sizeof kMagic && at >= last && at < s.read_to,
            std::string(what) + " outside what was read, or out of order");
    last = at + 1;
  }
}

void check(size_t size, const Scan& s, const std::vector<Seen>& seen) {
  require(s.size == size, "size is not the input's");
  require(s.read_to >= sizeof kMagic && s.read_to <= size, "read_to outside the input");
  require(s.complete == s.stopped.empty(),
          "complete, or says why it stopped: not both, not neither");
  require(!s.complete || s.read_to == size || !s.problems.empty(),
          "bytes after a complete file not reported");

  // The messages handed over, against the scan's figures.
  require(seen.size() == s.messages, "messages is not the number handed over");
  std::map<uint16_t, uint64_t> counts;
  uint64_t first = 0, last = 0;
  for (size_t i = 0; i < seen.size(); ++i) {
    const Seen& m = seen[i];
    require(m.at >= sizeof kMagic + kRecordPrefix + kMessageFixed && m.at + m.size <= s.read_to,
            "a message handed over from outside what was read");
    require(i == 0 || m.at >= seen[i - 1].at + seen[i - 1].size, "messages out of file order");
    ++counts[m.channel];
    first = i == 0 ? m.log_ns : std::min(first, m.log_ns);
    last = i == 0 ? m.log_ns : std::max(last, m.log_ns);
  }
  require(s.start_ns == first && s.end_ns == last, "time span is not the messages'");
  for (const auto& [ch, n] : s.counts) {
    const auto it = counts.find(ch);
    require((it == counts.end() ? 0 : it->second) == n,
            "count of channel " + std::to_string(ch) + " is not its messages'");
  }
  for (const auto& [ch, n] : counts)
    require(s.counts.count(ch) != 0, "a channel's messages not counted");
  for (const auto& [id, c] : s.channels) {
    require(id == c.id && s.counts.count(id) != 0, "a channel read has no count");
  }
  for (const auto& [id, x] : s.schemas) require(id == x.id && id != 0, "a schema under another id");

  // Chunks: whole, in order, each holding the messages it counts.
  uint64_t chunk_end = 0;
  size_t m = 0;
  for (const auto& c : s.chunks) {
    require(c.offset >= std::max<uint64_t>(chunk_end, sizeof kMagic) && c.length <= s.read_to &&
                c.offset <= s.read_to - c.length,
            "a chunk outside what was read, or overlapping the one before");
    chunk_end = c.offset + c.length;
    // A message's data starts past its record's start, and may be empty: an empty one outside
    // chunks ends where the next record starts, one at the end of a chunk where the chunk ends.
    while (m < seen.size() && seen[m].at <= c.offset) ++m;
    uint64_t inside = 0;
    for (; m < seen.size() && seen[m].at <= chunk_end; ++m) ++inside;
    require(inside == c.messages, "a chunk's message count is not the messages inside it");
  }
  in_order(s.chunks, s, "a chunk", [](const ChunkInfo& c) { return c.offset; });
  in_order(s.attachments, s, "an attachment", [](const AttachmentInfo& a) { return a.offset; });
  in_order(s.metadata, s, "a metadata record", [](const MetadataInfo& x) { return x.offset; });
  for (const auto& a : s.attachments)
    require(a.data.size() < size, "an attachment larger than the input");
}

// What was read of every message, attachment and record, kept so that the reads are not dropped.
volatile uint32_t g_sum = 0;

}  // namespace
}  // namespace rfdi::mcap

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rfdi::mcap;
  // libFuzzer's buffer is the input's size: a read past its end is ASan's to see.
  std::vector<Seen> seen;
  uint32_t sum = kCrcInit;
  const MessageSink take = [&](const MessageView& v) {
    require(v.data >= data && v.size <= size && v.data <= data + size - v.size,
            "a message's data outside the input");
    seen.push_back({static_cast<size_t>(v.data - data), v.size, v.channel, v.log_ns});
    sum = crc32_update(sum, v.data, v.size);  // every byte handed over is read
  };
  Scan s;
  try {
    s = scan(data, size, take);
  } catch (const McapError&) {
    require(!starts_as_mcap(data, size), "refused, though it starts with the magic and a Header");
    return 0;
  }
  require(starts_as_mcap(data, size), "read, though it does not start with the magic and a Header");
  check(size, s, seen);

  // As mcap-info and replay walk what was found.
  for (const auto& a : s.attachments) sum = crc32_update(sum, a.data.data(), a.data.size());
  for (const auto& x : s.metadata) {
    for (const auto& [k, v] : x.values) sum = crc32_update(sum, v.data(), v.size()) ^ k.size();
  }
  for (const auto& [id, c] : s.channels) {
    for (const auto& [k, v] : c.metadata) sum = crc32_update(sum, v.data(), v.size()) ^ k.size();
  }
  for (const auto& [id, x] : s.schemas) sum = crc32_update(sum, x.data.data(), x.data.size());

  // The same bytes, again: the same reading.
  const std::string d = digest(s);
  require(digest(scan(data, size)) == d, "a second scan of the same bytes differs");
  // Cut where it stopped (past the header): the same reading, stopped by the end of the bytes.
  if (!s.complete && s.read_to > sizeof kMagic) {
    const std::vector<uint8_t> bytes(data, data + s.read_to);  // a buffer of that size, for ASan
    const Scan cut = scan(bytes.data(), bytes.size());
    require(!cut.complete, "complete when cut where it stopped");
    require(digest(cut) == d,
            "cut where it stopped, it reads otherwise: " + s.stopped + " / " + cut.stopped);
  }
  g_sum = sum;
  return 0;
}
