#include "common/record/mcap.h"

#include <array>

namespace rfdi::mcap {
namespace {

// table[0] is the byte-at-a-time table; table[k][b] the CRC of byte b followed by k zero bytes,
// so eight bytes are folded in with eight lookups and no per-bit loop.
using Tables = std::array<std::array<uint32_t, 256>, 8>;

Tables make_tables() {
  Tables t{};
  for (uint32_t b = 0; b < 256; ++b) {
    uint32_t c = b;
    for (int i = 0; i < 8; ++i) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[0][b] = c;
  }
  for (uint32_t b = 0; b < 256; ++b) {
    for (size_t k = 1; k < 8; ++k) t[k][b] = (t[k - 1][b] >> 8) ^ t[0][t[k - 1][b] & 0xFFu];
  }
  return t;
}

const Tables& tables() {
  static const Tables t = make_tables();
  return t;
}

}  // namespace

uint32_t crc32_update(uint32_t crc, const void* data, size_t n) {
  const Tables& t = tables();
  const auto* p = static_cast<const uint8_t*>(data);
  while (n >= 8) {
    const uint32_t lo =
        crc ^ (static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
               static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24);
    crc = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^ t[4][lo >> 24] ^
          t[3][p[4]] ^ t[2][p[5]] ^ t[1][p[6]] ^ t[0][p[7]];
    p += 8;
    n -= 8;
  }
  while (n-- > 0) crc = (crc >> 8) ^ t[0][(crc ^ *p++) & 0xFFu];
  return crc;
}

namespace {

// Polynomials over GF(2) modulo the CRC's, in its reflected form (bit 31 is x^0): a * b.
uint32_t multiply(uint32_t a, uint32_t b) {
  uint32_t product = 0;
  for (uint32_t m = 1u << 31; m != 0; m >>= 1) {
    if ((a & m) != 0) product ^= b;
    b = (b & 1u) != 0 ? (b >> 1) ^ 0xEDB88320u : b >> 1;
  }
  return product;
}

// x^(8 n) modulo the polynomial: appending n zero bytes multiplies a CRC's remainder by it.
uint32_t x_to_8n(uint64_t n) {
  uint32_t p = 1u << 31;       // x^0
  uint32_t square = 1u << 23;  // x^8: one byte
  for (; n != 0; n >>= 1) {
    if ((n & 1u) != 0) p = multiply(p, square);
    square = multiply(square, square);
  }
  return p;
}

}  // namespace

// crc(A B) = crc(A) x^(8 |B|) + crc(B): the initial and final inversions cancel between the two
// (a CRC is affine in its message; both sides carry the same constants).
uint32_t crc32_combine(uint32_t crc_a, uint32_t crc_b, uint64_t length_b) {
  return multiply(x_to_8n(length_b), crc_a) ^ crc_b;
}

const char* op_name(uint8_t op) {
  switch (static_cast<Op>(op)) {
    case Op::kHeader:
      return "Header";
    case Op::kFooter:
      return "Footer";
    case Op::kSchema:
      return "Schema";
    case Op::kChannel:
      return "Channel";
    case Op::kMessage:
      return "Message";
    case Op::kChunk:
      return "Chunk";
    case Op::kMessageIndex:
      return "MessageIndex";
    case Op::kChunkIndex:
      return "ChunkIndex";
    case Op::kAttachment:
      return "Attachment";
    case Op::kAttachmentIndex:
      return "AttachmentIndex";
    case Op::kStatistics:
      return "Statistics";
    case Op::kMetadata:
      return "Metadata";
    case Op::kMetadataIndex:
      return "MetadataIndex";
    case Op::kSummaryOffset:
      return "SummaryOffset";
    case Op::kDataEnd:
      return "DataEnd";
  }
  return op >= 0x80 ? "private" : "unknown";
}

}  // namespace rfdi::mcap
