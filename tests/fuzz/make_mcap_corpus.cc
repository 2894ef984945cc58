// Writes the mcap harness's seeds (tests/fuzz/corpus/mcap/) from a real rfdi recording:
//   rfdi sim --duration 0.005 --record seed.mcap --report /dev/null
//   make_mcap_corpus seed.mcap tests/fuzz/corpus/mcap
// The recording is written again with mcap::Writer: its header, channels, messages, attachments
// and metadata as they are, in their order, but each schema cut to its type's name (every rfdi
// schema is the whole IDL, 8.5 kB, 14 of them twice over: 240 kB of text a fuzzer would spend
// its time mutating), the commit that wrote it (the header's library, the metadata's
// rfdi_commit) replaced by "seed", so that the seeds do not change with each commit, and in
// chunks of 1 kB (several chunks, each with its message indexes). The same recording gives the
// same seeds; a new one differs only in its report's wall_s and realtime_factor. The seeds, each
// a shape the reader must handle:
//   whole.mcap       the rewritten recording (CRCs, summary, footer: complete and consistent)
//   no-crc.mcap      the same without CRCs, so that changed bytes inside a chunk are parsed
//                    rather than stopped by its CRC
//   cut-chunk.mcap   cut inside its second chunk (a recorder killed while writing)
//   cut-summary.mcap cut inside the summary
//   damaged.mcap     no-crc.mcap with the length of the first chunk's last message overrunning
//                    the chunk
//   flipped.mcap     whole.mcap with a byte of the first chunk's messages changed (CRC mismatch)
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "common/record/mcap_reader.h"
#include "common/record/mcap_writer.h"

namespace rfdi::mcap {
namespace {

[[noreturn]] void die(const std::string& what) {
  std::fprintf(stderr, "make_mcap_corpus: %s\n", what.c_str());
  std::exit(1);
}

std::string read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) die(path + ": cannot read");
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

void write_all(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f.write(bytes.data(), static_cast<std::streamsize>(bytes.size())))
    die(path + ": cannot write");
}

const uint8_t* bytes(const std::string& s) { return reinterpret_cast<const uint8_t*>(s.data()); }

// A message of the recording, with where it was in the file (the order to write it in).
struct Message {
  uint64_t at;
  MessageView view;
  std::string data;
};

// The recording `in` rewritten to `path` (schemas cut to their names, 1 kB chunks); its bytes.
std::string rewrite(const std::string& in, const std::string& path, bool crc) {
  std::vector<Message> messages;
  const Scan s = scan(bytes(in), in.size(), [&](const MessageView& v) {
    messages.push_back({static_cast<uint64_t>(v.data - bytes(in)), v,
                        std::string(reinterpret_cast<const char*>(v.data), v.size)});
  });
  if (!s.complete || !s.problems.empty()) die("the recording is not whole: " + s.stopped);
  WriterOptions o;
  o.profile = s.profile;
  o.library = "rfdi (seed)";
  o.chunk_bytes = 1024;
  o.crc = crc;
  {
    Writer w(path, o);
    for (const auto& [id, x] : s.schemas) {
      if (w.add_schema(x.name, x.encoding, x.name) != id) die("schema ids not 1, 2, ...");
    }
    for (const auto& [id, c] : s.channels) {
      if (w.add_channel(c.schema_id, c.topic, c.message_encoding, c.metadata) != id) {
        die("channel ids not 1, 2, ...");
      }
    }
    // Messages, attachments and metadata in the recording's order.
    size_t a = 0, m = 0;
    const auto before = [](uint64_t x, const auto& list, size_t i) {
      return i == list.size() || x < list[i].offset;
    };
    const auto others_up_to = [&](uint64_t at) {
      while (true) {
        const bool attachment = a < s.attachments.size() && s.attachments[a].offset < at &&
                                before(s.attachments[a].offset, s.metadata, m);
        const bool metadata = !attachment && m < s.metadata.size() && s.metadata[m].offset < at;
        if (attachment) {
          const AttachmentInfo& x = s.attachments[a++];
          w.add_attachment(x.name, x.media_type, x.log_ns, x.create_ns, x.data);
        } else if (metadata) {
          const MetadataInfo& x = s.metadata[m++];
          Writer::StringMap values = x.values;
          if (values.count("rfdi_commit") != 0) values["rfdi_commit"] = "seed";
          w.add_metadata(x.name, values);
        } else {
          return;
        }
      }
    };
    for (const Message& x : messages) {
      others_up_to(x.at);
      w.write(x.view.channel, x.view.sequence, x.view.log_ns, x.view.publish_ns, x.data.data(),
              x.data.size());
    }
    others_up_to(UINT64_MAX);
    w.finish();
  }
  return read_all(path);
}

}  // namespace
}  // namespace rfdi::mcap

int main(int argc, char** argv) {
  using namespace rfdi::mcap;
  if (argc != 3) die("usage: make_mcap_corpus RECORDING.mcap DIR");
  const std::string in = read_all(argv[1]), dir = argv[2];
  const std::string whole = rewrite(in, dir + "/whole.mcap", true);
  const std::string no_crc = rewrite(in, dir + "/no-crc.mcap", false);
  const Scan s = scan(bytes(whole), whole.size());
  if (!s.complete || !s.problems.empty() || s.chunks.size() < 3) die("the rewrite is not whole");
  const ChunkInfo& first = s.chunks[0];
  const ChunkInfo& second = s.chunks[1];
  write_all(dir + "/cut-chunk.mcap", whole.substr(0, second.offset + second.length / 2));
  write_all(dir + "/cut-summary.mcap", whole.substr(0, whole.size() - 100));

  // The last message record of the first chunk: its records start after the chunk's fixed fields
  // and its compression string (empty), 8 + 8 + 8 + 4 + 4 + 8 bytes into its content.
  const auto length_at = [&](size_t r) {
    uint64_t len = 0;
    for (int i = 0; i < 8; ++i)
      len |= static_cast<uint64_t>(static_cast<uint8_t>(no_crc[r + 1 + i])) << (8 * i);
    return len;
  };
  size_t last = first.offset + kRecordPrefix + 40;
  while (last + kRecordPrefix + length_at(last) < first.offset + first.length) {
    last += kRecordPrefix + length_at(last);
  }
  std::string damaged = no_crc;
  damaged[last + 1 + 2] = static_cast<char>(0x40);  // its length grows past 4 MiB
  write_all(dir + "/damaged.mcap", damaged);
  std::string flipped = whole;
  flipped[first.offset + first.length - 10] ^= 0x40;
  write_all(dir + "/flipped.mcap", flipped);
  std::printf("%zu chunks, %zu messages; whole.mcap %zu bytes\n", s.chunks.size(),
              static_cast<size_t>(s.messages), whole.size());
  return 0;
}
