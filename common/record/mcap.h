// The MCAP container format (version 0), as its public specification defines it: the magic, the
// record opcodes, and the little-endian primitives every record is made of. Shared by the writer
// (mcap_writer.h) and the reader (mcap_reader.h); nothing here knows of rfdi or DDS.
//
// A file is <magic><header><data section>[<summary section>][<summary offset section>]<footer>
// <magic>; each section a run of records <opcode u8><content length u64><content>. Integers are
// little-endian; a String is a u32 byte length and UTF-8 bytes; a Map or an Array a u32 byte
// length and its entries; a Timestamp a u64 of nanoseconds since an epoch the file's user knows.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace rfdi::mcap {

class McapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// 0x89 "MCAP" '0' (major version 0) "\r\n": at the start and at the end of every file.
inline constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

enum class Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// Opcode and content length: the 9 bytes before every record's content.
inline constexpr size_t kRecordPrefix = 9;
// A Message record's content before its data: channel u16, sequence u32, log and publish time.
inline constexpr size_t kMessageFixed = 2 + 4 + 8 + 8;
// The Footer's content: summary_start u64, summary_offset_start u64, summary_crc u32.
inline constexpr size_t kFooterContent = 8 + 8 + 4;

// Appends MCAP primitives to a byte buffer. Records are built by reserving their 9-byte prefix
// (begin()) and filling the length in once the content is written (end()).
class Bytes {
 public:
  void u8(uint8_t v) { buf_.push_back(v); }
  void u16(uint16_t v) { le(v, 2); }
  void u32(uint32_t v) { le(v, 4); }
  void u64(uint64_t v) { le(v, 8); }
  void raw(const void* p, size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    buf_.insert(buf_.end(), b, b + n);
  }
  void str(std::string_view s) {
    u32(static_cast<uint32_t>(s.size()));
    raw(s.data(), s.size());
  }
  // A record: returns the offset of its prefix, for end().
  size_t begin(Op op) {
    const size_t at = buf_.size();
    u8(static_cast<uint8_t>(op));
    u64(0);
    return at;
  }
  void end(size_t record) { put_u64(record + 1, buf_.size() - record - kRecordPrefix); }
  // A u32 byte length to fill in later (Map, Array): returns its offset, for end_length().
  size_t begin_length() {
    const size_t at = buf_.size();
    u32(0);
    return at;
  }
  void end_length(size_t at) { put_u32(at, static_cast<uint32_t>(buf_.size() - at - 4)); }
  void put_u32(size_t at, uint32_t v) {
    for (int i = 0; i < 4; ++i) buf_[at + i] = static_cast<uint8_t>(v >> (8 * i));
  }
  void put_u64(size_t at, uint64_t v) {
    for (int i = 0; i < 8; ++i) buf_[at + i] = static_cast<uint8_t>(v >> (8 * i));
  }

  [[nodiscard]] const uint8_t* data() const { return buf_.data(); }
  [[nodiscard]] size_t size() const { return buf_.size(); }
  void clear() { buf_.clear(); }
  void reserve(size_t n) { buf_.reserve(n); }

 private:
  void le(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) buf_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t> buf_;
};

// Reads MCAP primitives from a span of bytes; every read past the end throws McapError (a
// record shorter than its fields: a damaged file).
class Cursor {
 public:
  Cursor(const uint8_t* p, size_t n) : p_(p), n_(n) {}
  uint8_t u8() { return static_cast<uint8_t>(le(1)); }
  uint16_t u16() { return static_cast<uint16_t>(le(2)); }
  uint32_t u32() { return static_cast<uint32_t>(le(4)); }
  uint64_t u64() { return le(8); }
  std::string str() { return std::string(span(u32())); }
  std::string_view span(uint64_t n) {
    need(n);
    std::string_view s(reinterpret_cast<const char*>(p_ + at_), static_cast<size_t>(n));
    at_ += static_cast<size_t>(n);
    return s;
  }
  // A Map or Array: a cursor over its entries (its u32 byte length read here).
  Cursor sub() {
    const uint32_t n = u32();
    need(n);
    Cursor c(p_ + at_, n);
    at_ += n;
    return c;
  }
  [[nodiscard]] bool done() const { return at_ == n_; }
  [[nodiscard]] size_t at() const { return at_; }
  [[nodiscard]] size_t left() const { return n_ - at_; }

 private:
  void need(uint64_t n) const {
    if (n > n_ - at_) throw McapError("a record shorter than its fields");
  }
  uint64_t le(int n) {
    need(static_cast<uint64_t>(n));
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(p_[at_ + i]) << (8 * i);
    at_ += static_cast<size_t>(n);
    return v;
  }
  const uint8_t* p_;
  size_t n_;
  size_t at_ = 0;
};

// CRC-32 as MCAP uses it (ISO-HDLC / IEEE 802.3: reflected polynomial 0xEDB88320, initial and
// final value 0xFFFFFFFF; crc32("123456789") = 0xCBF43926). Incremental: crc = crc32_update(crc,
// ...) from kCrcInit, then crc32_final(crc). 8 bytes per table round (slicing by 8).
inline constexpr uint32_t kCrcInit = 0xFFFFFFFFu;
[[nodiscard]] uint32_t crc32_update(uint32_t crc, const void* data, size_t n);
[[nodiscard]] inline uint32_t crc32_final(uint32_t crc) { return crc ^ 0xFFFFFFFFu; }
[[nodiscard]] inline uint32_t crc32(const void* data, size_t n) {
  return crc32_final(crc32_update(kCrcInit, data, n));
}
// The CRC of A followed by B from crc32(A), crc32(B) and B's length: the writer's data-section
// CRC takes in each chunk's records by their CRC instead of reading them a second time. O(log n).
[[nodiscard]] uint32_t crc32_combine(uint32_t crc_a, uint32_t crc_b, uint64_t length_b);

[[nodiscard]] const char* op_name(uint8_t op);

}  // namespace rfdi::mcap
