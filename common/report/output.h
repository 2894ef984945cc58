// Output files (the report, the trace, the sweep's tables): written whole or not at all, and never
// replacing what they should not.
//
// A path is followed through its symlinks (the links are kept). What it names then decides:
//   - a regular file, or nothing yet: the data goes to a temporary file beside it, renamed over
//     it once complete, so the file is the old one or the whole new one (its mode is kept);
//   - a device or a fifo (/dev/null, /dev/stdout on a pipe, a named pipe someone reads): the data
//     is written through it, in order; nothing is renamed over it (opening a fifo waits for its
//     reader, as any writer to it does);
//   - a directory or a socket: refused.
// Errors are std::runtime_error naming the path and the reason.
#pragma once

#include <cstdio>
#include <string>

namespace rfdi {

// "" if both outputs can be written, else the first reason, naming the output ("report" or
// "trace") and its path: a directory, a socket, a directory that does not exist or cannot be
// written, a device or fifo that cannot be written, or both names for one file (a character
// device such as /dev/null may take both). Either path may be "" (not written). Checks what it can
// before a run starts; writing can still fail later (a full disk), and says so then.
[[nodiscard]] std::string check_output_paths(const std::string& report, const std::string& trace);
// The same with the recording (--record, "recording"): any two of the three the same file is
// refused likewise. A recording is written in place, not through a temporary file
// (common/record/mcap_writer.h), but needs the same: a file it may create or replace.
[[nodiscard]] std::string check_output_paths(const std::string& report, const std::string& trace,
                                             const std::string& recording);

// One output being written. The destructor of an output not committed removes its temporary file
// (a run that failed leaves no half-written file); what went through a device or fifo stays.
class OutputFile {
 public:
  // Opens `path` as described above. Throws std::runtime_error.
  explicit OutputFile(std::string path);
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  [[nodiscard]] FILE* stream() const { return f_; }
  // Flushes and closes; a regular file is synced and renamed into place. Throws
  // std::runtime_error (the temporary file is then removed).
  void commit();

 private:
  std::string path_;    // as given
  std::string target_;  // path_ through its symlinks
  std::string tmp_;     // the temporary file, or "" when writing through
  FILE* f_ = nullptr;
};

// Writes `text` to `path` as an OutputFile. Throws std::runtime_error naming the path.
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace rfdi
