// The MCAP writer (common/record/mcap_writer.h) checked against the format's specification by an
// independent reading in this test (the footer, summary offsets and chunk layout parsed by hand
// here, the CRCs by a bitwise CRC-32), and by the scanning reader (mcap_reader.h), which checks
// every index and the summary against the data; files cut off at every length read up to their
// last whole chunk.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "common/record/mcap_reader.h"
#include "common/record/mcap_writer.h"

namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
}  // namespace

#if !defined(__SANITIZE_ADDRESS__)
extern "C" void* __libc_malloc(size_t);
extern "C" void* malloc(size_t n) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
  return __libc_malloc(n);
}
#endif

namespace rfdi::mcap {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

uint64_t le(const std::string& b, size_t at, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i)
    v |= static_cast<uint64_t>(static_cast<uint8_t>(b[at + i])) << (8 * i);
  return v;
}

// CRC-32 bit by bit, straight from its definition (reflected 0xEDB88320): the writer's table
// version must agree.
uint32_t bitwise_crc(const std::string& b, size_t from, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = from; i < from + n; ++i) {
    c ^= static_cast<uint8_t>(b[i]);
    for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? (c >> 1) ^ 0xEDB88320u : c >> 1;
  }
  return ~c;
}

class McapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/rfdi-mcap-test-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::system(("rm -rf " + dir_).c_str()); }

  // A file of 3 channels (two schemas), `messages` messages each of `bytes` bytes, a metadata
  // record and two attachments; chunks of `chunk` bytes.
  std::string write_file(int messages, size_t bytes, size_t chunk,
                         uint64_t chunk_ns = 1'000'000'000) {
    const std::string path = dir_ + "/t.mcap";
    WriterOptions o;
    o.library = "mcap_test";
    o.chunk_bytes = chunk;
    o.chunk_ns = chunk_ns;
    Writer w(path, o);
    const uint16_t a = w.add_schema("pkg::A", "omgidl", "module pkg { struct A { long x; }; };");
    const uint16_t b = w.add_schema("pkg::B", "omgidl", "module pkg { struct B { long y; }; };");
    channels_ = {w.add_channel(a, "/a", "cdr", {{"owner", "test"}}), w.add_channel(b, "/b", "cdr"),
                 w.add_channel(a, "/c", "cdr")};
    w.add_attachment("config.txt", "text/plain", 5, 0, "the configuration");
    w.add_metadata("run", {{"mode", "test"}, {"seed", "1"}});
    std::string data(bytes, '\0');
    for (int i = 0; i < messages; ++i) {
      for (size_t j = 0; j < bytes; ++j) data[j] = static_cast<char>(i + j);
      // Log times not in order across channels (a recorder drains its readers in turn).
      const uint64_t t = 1000 + static_cast<uint64_t>(i) * 1000000 + (i % 3 == 1 ? 0 : 500);
      w.write(channels_[i % 3], static_cast<uint32_t>(i + 1), t, t - 7, data.data(), data.size());
    }
    w.add_attachment("report.json", "application/json", 99, 3, "{\"ok\": true}");
    w.finish();
    return read_all(path);
  }

  std::string dir_;
  std::vector<uint16_t> channels_;
};

TEST(Crc32, CheckValue) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32("", 0), 0u);
  const std::string long_text(1000, 'x');
  EXPECT_EQ(crc32(long_text.data(), long_text.size()), bitwise_crc(long_text, 0, long_text.size()));
  uint32_t c = kCrcInit;
  c = crc32_update(c, long_text.data(), 333);
  c = crc32_update(c, long_text.data() + 333, 667);
  EXPECT_EQ(crc32_final(c), bitwise_crc(long_text, 0, long_text.size()));
}

TEST(Crc32, CombinedIsTheCrcOfTheWhole) {
  std::string s;
  for (int i = 0; i < 5000; ++i) s += static_cast<char>(i * 7 + i / 13);
  for (size_t cut : {0, 1, 7, 8, 9, 100, 2500, 4999, 5000}) {
    const uint32_t a = crc32(s.data(), cut), b = crc32(s.data() + cut, s.size() - cut);
    EXPECT_EQ(crc32_combine(a, b, s.size() - cut), bitwise_crc(s, 0, s.size())) << cut;
  }
}

// The layout read by hand: magic, header, footer, summary offsets naming whole groups of one
// opcode, chunks whose CRC is their records', message indexes right after each chunk.
TEST_F(McapTest, LayoutIsTheSpecifications) {
  const std::string f = write_file(200, 100, 4096);
  const std::string magic("\x89MCAP0\r\n", 8);
  ASSERT_GT(f.size(), 100u);
  EXPECT_EQ(f.substr(0, 8), magic);
  EXPECT_EQ(f.substr(f.size() - 8), magic);
  EXPECT_EQ(static_cast<uint8_t>(f[8]), 0x01);  // Header first
  // Footer: opcode 2, length 20, then summary_start, summary_offset_start, crc; then the magic.
  const size_t footer = f.size() - 8 - 29;
  ASSERT_EQ(static_cast<uint8_t>(f[footer]), 0x02);
  EXPECT_EQ(le(f, footer + 1, 8), 20u);
  const uint64_t summary_start = le(f, footer + 9, 8);
  const uint64_t offsets_start = le(f, footer + 17, 8);
  ASSERT_GT(summary_start, 0u);
  ASSERT_GT(offsets_start, summary_start);
  EXPECT_EQ(le(f, footer + 25, 4), bitwise_crc(f, summary_start, footer + 25 - summary_start));
  // Data End right before the summary: its CRC covers every byte before it.
  const size_t data_end = summary_start - 13;
  ASSERT_EQ(static_cast<uint8_t>(f[data_end]), 0x0F);
  EXPECT_EQ(le(f, data_end + 9, 4), bitwise_crc(f, 0, data_end));
  // Each summary offset: a group of records of its opcode, back to back, nothing else.
  std::set<int> groups;
  for (size_t at = offsets_start; at < footer;) {
    ASSERT_EQ(static_cast<uint8_t>(f[at]), 0x0E);
    const int op = static_cast<uint8_t>(f[at + 9]);
    const uint64_t start = le(f, at + 10, 8), length = le(f, at + 18, 8);
    groups.insert(op);
    for (uint64_t r = start; r < start + length; r += 9 + le(f, r + 1, 8)) {
      EXPECT_EQ(static_cast<uint8_t>(f[r]), op) << "in the group of " << op;
      ASSERT_LE(r + 9 + le(f, r + 1, 8), start + length);
    }
    at += 9 + le(f, at + 1, 8);
  }
  EXPECT_EQ(groups, (std::set<int>{0x03, 0x04, 0x08, 0x0A, 0x0B, 0x0D}));
  // The data section: chunks, each followed by one message index per channel it holds.
  int chunks = 0;
  uint64_t messages = 0;
  for (size_t at = 8; at < data_end;) {
    const int op = static_cast<uint8_t>(f[at]);
    const uint64_t len = le(f, at + 1, 8);
    if (op == 0x06) {
      ++chunks;
      const uint64_t size = le(f, at + 9 + 16, 8);
      const size_t records = at + 9 + 8 + 8 + 8 + 4 + 4 + 8;  // compression "" is 4 bytes
      EXPECT_EQ(le(f, at + 9 + 24, 4), bitwise_crc(f, records, size));
      EXPECT_EQ(records + size, at + 9 + len);
      for (size_t r = records; r < records + size; r += 9 + le(f, r + 1, 8)) {
        EXPECT_EQ(static_cast<uint8_t>(f[r]), 0x05);
        ++messages;
      }
      EXPECT_EQ(static_cast<uint8_t>(f[at + 9 + len]), 0x07)
          << "a message index after chunk " << chunks;
    }
    at += 9 + len;
  }
  EXPECT_GT(chunks, 4);
  EXPECT_EQ(messages, 200u);
}

TEST_F(McapTest, ReaderFindsEverythingConsistent) {
  const std::string f = write_file(300, 64, 2000);
  std::vector<MessageView> seen;
  std::vector<std::string> payloads;
  const Scan s =
      scan(reinterpret_cast<const uint8_t*>(f.data()), f.size(), [&](const MessageView& m) {
        seen.push_back(m);
        payloads.emplace_back(reinterpret_cast<const char*>(m.data), m.size);
      });
  EXPECT_TRUE(s.complete) << s.stopped;
  EXPECT_TRUE(s.summary);
  EXPECT_TRUE(s.problems.empty()) << s.problems.front();
  EXPECT_EQ(s.read_to, f.size());
  EXPECT_EQ(s.library, "mcap_test");
  ASSERT_EQ(s.schemas.size(), 2u);
  EXPECT_EQ(s.schemas.at(1).name, "pkg::A");
  EXPECT_EQ(s.schemas.at(2).encoding, "omgidl");
  ASSERT_EQ(s.channels.size(), 3u);
  EXPECT_EQ(s.channels.at(channels_[0]).metadata.at("owner"), "test");
  EXPECT_EQ(s.channels.at(channels_[1]).topic, "/b");
  EXPECT_EQ(s.messages, 300u);
  for (uint16_t c : channels_) EXPECT_EQ(s.counts.at(c), 100u);
  ASSERT_EQ(seen.size(), 300u);
  for (size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].sequence, i + 1);
    EXPECT_EQ(seen[i].channel, channels_[i % 3]);
    EXPECT_EQ(seen[i].log_ns - seen[i].publish_ns, 7u);
    ASSERT_EQ(payloads[i].size(), 64u);
    EXPECT_EQ(static_cast<uint8_t>(payloads[i][5]), static_cast<uint8_t>(i + 5));
  }
  EXPECT_EQ(s.start_ns, 1500u);
  EXPECT_EQ(s.end_ns, 1000u + 299u * 1000000u + 500u);
  ASSERT_EQ(s.attachments.size(), 2u);
  EXPECT_EQ(s.attachments[0].name, "config.txt");
  EXPECT_EQ(s.attachments[0].data, "the configuration");
  EXPECT_EQ(s.attachments[1].media_type, "application/json");
  ASSERT_EQ(s.metadata.size(), 1u);
  EXPECT_EQ(s.metadata[0].values.at("seed"), "1");
}

TEST_F(McapTest, ChunksCloseOnLogTimeToo) {
  // 1 ms between messages, chunks of 10 ms: ~10 messages a chunk, whatever their size, each
  // spanning less than 10 ms of log time.
  const std::string f = write_file(100, 8, 1 << 20, 10'000'000);
  const Scan s = scan(reinterpret_cast<const uint8_t*>(f.data()), f.size());
  EXPECT_TRUE(s.complete);
  EXPECT_TRUE(s.problems.empty());
  EXPECT_GE(s.chunks.size(), 9u);
  EXPECT_LE(s.chunks.size(), 11u);
  for (const auto& c : s.chunks) EXPECT_LT(c.end_ns - c.start_ns, 10'000'000u);
}

// A file cut at any length (a recorder killed while writing) reads up to its last whole chunk:
// exactly the messages of the chunks that end before the cut, and says where it stopped.
TEST_F(McapTest, CutAnywhereReadsUpToTheLastWholeChunk) {
  const std::string f = write_file(120, 50, 1500);
  const Scan whole = scan(reinterpret_cast<const uint8_t*>(f.data()), f.size());
  ASSERT_GT(whole.chunks.size(), 3u);
  const size_t header_end = 8 + 9 + le(f, 9, 8);
  for (size_t cut = header_end; cut < f.size(); cut += 1 + cut % 7) {
    const Scan s = scan(reinterpret_cast<const uint8_t*>(f.data()), cut);
    EXPECT_FALSE(s.complete) << cut;
    EXPECT_FALSE(s.stopped.empty()) << cut;
    EXPECT_LE(s.read_to, cut);
    uint64_t want = 0;
    size_t whole_chunks = 0;
    for (const auto& c : whole.chunks) {
      if (c.offset + c.length > cut) break;
      want += c.messages;
      ++whole_chunks;
    }
    ASSERT_EQ(s.chunks.size(), whole_chunks) << "cut at " << cut << ": " << s.stopped;
    ASSERT_EQ(s.messages, want) << "cut at " << cut;
    EXPECT_TRUE(s.problems.empty()) << cut << ": " << s.problems.front();
    if (cut > whole.chunks.front().offset) {
      EXPECT_EQ(s.channels.size(), 3u);
    }
  }
}

TEST_F(McapTest, ADamagedChunkStopsTheScanThere) {
  std::string f = write_file(120, 50, 1500);
  const Scan whole = scan(reinterpret_cast<const uint8_t*>(f.data()), f.size());
  ASSERT_GT(whole.chunks.size(), 3u);
  const ChunkInfo& third = whole.chunks[2];
  f[third.offset + third.length - 10] ^= 0x40;  // a byte of its last message
  const Scan s = scan(reinterpret_cast<const uint8_t*>(f.data()), f.size());
  EXPECT_FALSE(s.complete);
  EXPECT_EQ(s.chunks.size(), 2u);
  EXPECT_NE(s.stopped.find("chunk 3"), std::string::npos) << s.stopped;
  EXPECT_NE(s.stopped.find("CRC"), std::string::npos) << s.stopped;
}

// A chunk without a CRC (a writer may leave it 0) whose last message's length overruns it: none
// of its messages is read, though those before the damage are whole; the scan stops there, with
// the messages of the chunks before it, and lists no problem of the chunk it did not read (found
// by the fuzz harness tests/fuzz/mcap.cc: the first messages of such a chunk were handed over
// and counted, from a chunk the scan did not list).
TEST_F(McapTest, ADamagedChunkWithoutCrcIsNotReadInPart) {
  std::string f = write_file(120, 50, 1500);
  const Scan whole = scan(reinterpret_cast<const uint8_t*>(f.data()), f.size());
  ASSERT_GT(whole.chunks.size(), 3u);
  const ChunkInfo& third = whole.chunks[2];
  ASSERT_GT(third.messages, 1u);
  const size_t content = third.offset + kRecordPrefix;
  for (int i = 0; i < 4; ++i) f[content + 24 + i] = 0;  // its CRC: 0, not computed
  f[content + 16] ^= 1;  // its uncompressed_size: not its records' size
  // Its records follow start, end, uncompressed size, CRC, compression "" and records size.
  size_t last = content + 40;
  while (last + kRecordPrefix + le(f, last + 1, 8) < third.offset + third.length) {
    last += kRecordPrefix + le(f, last + 1, 8);
  }
  ASSERT_EQ(static_cast<uint8_t>(f[last]), static_cast<uint8_t>(Op::kMessage));
  f[last + 1 + 2] = 0x40;  // its length: 4 MiB more

  uint64_t handed_over = 0;
  const Scan s = scan(reinterpret_cast<const uint8_t*>(f.data()), f.size(),
                      [&](const MessageView&) { ++handed_over; });
  EXPECT_FALSE(s.complete);
  ASSERT_EQ(s.chunks.size(), 2u);
  EXPECT_EQ(s.messages, whole.chunks[0].messages + whole.chunks[1].messages);
  EXPECT_EQ(handed_over, s.messages);
  uint64_t counted = 0;
  for (const auto& [ch, n] : s.counts) counted += n;
  EXPECT_EQ(counted, s.messages);
  EXPECT_EQ(s.read_to, third.offset);
  EXPECT_TRUE(s.problems.empty()) << s.problems.front();
  EXPECT_NE(s.stopped.find("damaged Chunk record at offset " + std::to_string(third.offset)),
            std::string::npos)
      << s.stopped;
}

// Bytes changed anywhere (a damaged disk, a crafted file): the scan stops or reports, never reads
// outside the bytes or crashes. 3000 files, each with 1 to 4 bytes changed at random (fixed seed).
TEST_F(McapTest, DamagedFilesAreScannedSafely) {
  const std::string f = write_file(60, 40, 1000);
  std::mt19937 rng(7);
  int stopped = 0, refused = 0;
  for (int i = 0; i < 3000; ++i) {
    std::string g = f;
    const int changes = 1 + static_cast<int>(rng() % 4);
    for (int c = 0; c < changes; ++c) g[rng() % g.size()] = static_cast<char>(rng());
    try {
      const Scan s = scan(reinterpret_cast<const uint8_t*>(g.data()), g.size());
      EXPECT_LE(s.read_to, g.size());
      EXPECT_LE(s.chunks.size(), 10u);
      stopped += !s.complete || !s.problems.empty();
    } catch (const McapError&) {
      ++refused;  // the magic or the header hit
    }
  }
  EXPECT_GT(stopped, 2000) << "most damage is found";
  EXPECT_LT(refused, 300);
}

// Files of many index records, each checked against the records it names: the checks take time
// in proportion to the file (found reading the reader for the fuzz harness: every message index
// counted its chunk's messages again, every summary offset went through the whole summary, and
// every chunk, attachment and metadata index through every chunk, attachment or metadata record:
// a crafted file of 10 MB took minutes). Each file here took over 30 s that way.
namespace crafted {

Bytes start() {
  Bytes b;
  b.raw(kMagic, sizeof kMagic);
  const size_t r = b.begin(Op::kHeader);
  b.str("");
  b.str("crafted");
  b.end(r);
  return b;
}
// Data End (no CRC); returns where the summary starts.
uint64_t data_end(Bytes& b) {
  const size_t r = b.begin(Op::kDataEnd);
  b.u32(0);
  b.end(r);
  return b.size();
}
// Statistics of `chunks` empty chunks and `attachments` empty attachments, nothing else.
void statistics(Bytes& b, uint32_t chunks, uint32_t attachments) {
  const size_t r = b.begin(Op::kStatistics);
  b.u64(0);
  b.u16(0);
  for (const uint32_t n : {0u, attachments, 0u, chunks}) b.u32(n);
  b.u64(0);
  b.u64(0);
  b.u32(0);
  b.end(r);
}
void footer(Bytes& b, uint64_t summary_start, uint64_t offsets_start) {
  const size_t r = b.begin(Op::kFooter);
  b.u64(summary_start);
  b.u64(offsets_start);
  b.u32(0);
  b.end(r);
  b.raw(kMagic, sizeof kMagic);
}
Scan read(const Bytes& b) { return scan(b.data(), b.size()); }

}  // namespace crafted

TEST(McapCrafted, ManyIndexRecordsAreCheckedInLinearTime) {
  const auto t0 = std::chrono::steady_clock::now();
  {  // 150000 summary offsets, each of the summary offset group itself
    constexpr int kN = 150000;
    Bytes b = crafted::start();
    const uint64_t summary = crafted::data_end(b);
    crafted::statistics(b, 0, 0);
    const uint64_t offsets = b.size();
    for (int i = 0; i < kN; ++i) {
      const size_t r = b.begin(Op::kSummaryOffset);
      b.u8(static_cast<uint8_t>(Op::kSummaryOffset));
      b.u64(offsets);
      b.u64(static_cast<uint64_t>(kN) * (kRecordPrefix + 17));
      b.end(r);
    }
    crafted::footer(b, summary, offsets);
    const Scan s = crafted::read(b);
    EXPECT_TRUE(s.complete) << s.stopped;
    EXPECT_TRUE(s.problems.empty()) << s.problems.front();
  }
  {  // a chunk of 100000 messages on channel 1, then 100000 message indexes of channel 2
    constexpr int kN = 100000;
    Bytes b = crafted::start();
    size_t r = b.begin(Op::kChannel);
    b.u16(1);
    b.u16(0);
    b.str("/t");
    b.str("");
    b.u32(0);
    b.end(r);
    Bytes records;
    for (int i = 0; i < kN; ++i) {
      const size_t m = records.begin(Op::kMessage);
      records.u16(1);
      records.u32(0);
      records.u64(5);
      records.u64(5);
      records.end(m);
    }
    r = b.begin(Op::kChunk);
    b.u64(5);
    b.u64(5);
    b.u64(records.size());
    b.u32(0);
    b.str("");
    b.u64(records.size());
    b.raw(records.data(), records.size());
    b.end(r);
    for (int i = 0; i < kN; ++i) {
      const size_t x = b.begin(Op::kMessageIndex);
      b.u16(2);
      b.u32(0);
      b.end(x);
    }
    const Scan s = crafted::read(b);
    EXPECT_EQ(s.messages, static_cast<uint64_t>(kN));
    EXPECT_TRUE(s.problems.empty()) << s.problems.front();
  }
  {  // 100000 empty chunks and as many attachments, indexed in the reverse order
    constexpr int kN = 100000;
    Bytes b = crafted::start();
    std::vector<uint64_t> chunks, attachments;
    for (int i = 0; i < kN; ++i) {
      chunks.push_back(b.size());
      size_t r = b.begin(Op::kChunk);
      for (int k = 0; k < 3; ++k) b.u64(0);
      b.u32(0);
      b.str("");
      b.u64(0);
      b.end(r);
      attachments.push_back(b.size());
      r = b.begin(Op::kAttachment);
      b.u64(0);
      b.u64(0);
      b.str("a" + std::to_string(i));
      b.str("");
      b.u64(0);
      b.u32(0);
      b.end(r);
    }
    const uint64_t summary = crafted::data_end(b);
    crafted::statistics(b, kN, kN);
    for (int i = kN - 1; i >= 0; --i) {
      size_t r = b.begin(Op::kChunkIndex);
      b.u64(0);
      b.u64(0);
      b.u64(chunks[i]);
      b.u64(kRecordPrefix + 40);
      b.u32(0);
      b.u64(0);
      b.str("");
      b.end(r);
      r = b.begin(Op::kAttachmentIndex);
      b.u64(attachments[i]);
      for (int k = 0; k < 4; ++k) b.u64(0);
      b.str("a" + std::to_string(i));
      b.str("");
      b.end(r);
    }
    crafted::footer(b, summary, 0);
    const Scan s = crafted::read(b);
    EXPECT_TRUE(s.complete) << s.stopped;
    EXPECT_EQ(s.chunks.size(), static_cast<size_t>(kN));
    EXPECT_TRUE(s.problems.empty()) << s.problems.front();
  }
  // Well under a second each, even sanitized; the old checks took over 30 s each.
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 15.0);
}

// The header is the first record: a later one, whole or damaged, changes nothing of the file's
// header (found by the fuzz harness: a damaged second header's profile replaced the first's).
TEST(McapCrafted, OnlyTheFirstHeaderIsTheFiles) {
  Bytes b = crafted::start();
  size_t r = b.begin(Op::kHeader);
  b.str("other");
  b.str("someone else");
  b.end(r);
  Scan s = crafted::read(b);
  EXPECT_EQ(s.library, "crafted");
  EXPECT_EQ(s.profile, "");
  ASSERT_EQ(s.problems.size(), 1u);
  EXPECT_NE(s.problems[0].find("a Header record after the first"), std::string::npos);

  b = crafted::start();
  r = b.begin(Op::kHeader);
  b.str("other");
  b.u32(100);  // a library of 100 bytes, none there
  b.end(r);
  s = crafted::read(b);
  EXPECT_FALSE(s.complete);
  EXPECT_EQ(s.profile, "");
  EXPECT_EQ(s.library, "crafted");
  EXPECT_EQ(s.read_to, r);
  EXPECT_NE(s.stopped.find("a damaged Header record"), std::string::npos) << s.stopped;
}

TEST_F(McapTest, NotMcapIsRefused) {
  const std::string junk = "hello, this is not a recording";
  EXPECT_THROW((void)scan(reinterpret_cast<const uint8_t*>(junk.data()), junk.size()), McapError);
  EXPECT_THROW((void)scan_file(dir_ + "/none.mcap"), McapError);
}

TEST_F(McapTest, BadUseAndBadPathsThrow) {
  EXPECT_THROW(Writer(dir_ + "/no/such/dir/x.mcap", {}), McapError);
  Writer w(dir_ + "/x.mcap", {});
  EXPECT_THROW(w.write(5, 0, 0, 0, "x", 1), McapError);
  EXPECT_THROW((void)w.add_channel(3, "/t", "cdr"), McapError);  // no such schema
  w.finish();
  EXPECT_THROW(w.finish(), McapError);
  const Scan s = scan_file(dir_ + "/x.mcap");
  EXPECT_TRUE(s.complete);
  EXPECT_TRUE(s.problems.empty());
  EXPECT_EQ(s.messages, 0u);
}

TEST_F(McapTest, AWriterDestroyedUnfinishedFinishesTheFile) {
  {
    Writer w(dir_ + "/y.mcap", {});
    const uint16_t c = w.add_channel(0, "/raw", "");
    w.write(c, 1, 10, 10, "abc", 3);
  }
  const Scan s = scan_file(dir_ + "/y.mcap");
  EXPECT_TRUE(s.complete);
  EXPECT_EQ(s.messages, 1u);
}

#if !defined(__SANITIZE_ADDRESS__)
// A message added to the open chunk allocates nothing once the chunk's buffer and the channel's
// index have grown (the recorder's cost per sample is a copy).
TEST_F(McapTest, WriteAllocatesNothingWithinAChunk) {
  WriterOptions o;
  o.chunk_bytes = 1 << 20;
  Writer w(dir_ + "/z.mcap", o);
  const uint16_t c = w.add_channel(0, "/raw", "");
  const std::string data(100, 'x');
  for (int i = 0; i < 3000; ++i) w.write(c, i, i, i, data.data(), data.size());
  w.flush_chunk();  // the buffers keep their size
  allocations = 0;
  counting = true;
  for (int i = 0; i < 1000; ++i) w.write(c, i, 4000 + i, i, data.data(), data.size());
  counting = false;
  EXPECT_EQ(allocations.load(), 0);
  w.finish();
}
#endif

}  // namespace
}  // namespace rfdi::mcap
