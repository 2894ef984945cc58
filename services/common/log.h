// Logging for the services (spdlog): text to the terminal (stderr), and, when asked, JSON lines
// to a file, one object per line: {"time", "mono_ns", "level", "service", "msg"}. mono_ns is
// CLOCK_MONOTONIC, so lines of several services on one host can be ordered and compared with a
// test's own clock.
#pragma once

#include <spdlog/spdlog.h>

#include <memory>
#include <string>

namespace rfdi {

// Throws std::runtime_error if json_path cannot be opened.
std::shared_ptr<spdlog::logger> make_logger(const std::string& service, const std::string& json_path);

// An input check that failed: counted, and logged the first time per topic (then every 10000th,
// so a flood is visible without flooding the log).
class RejectLog {
 public:
  RejectLog(spdlog::logger& log, std::string topic) : log_(log), topic_(std::move(topic)) {}
  void reject(int64_t k, const std::string& why) {
    ++count_;
    if (count_ == 1 || count_ % 10000 == 0) {
      log_.warn("dropped a sample on {} (step {}): {} [{} dropped so far]", topic_, k, why, count_);
    }
  }
  [[nodiscard]] uint64_t count() const { return count_; }

 private:
  spdlog::logger& log_;
  std::string topic_;
  uint64_t count_ = 0;
};

}  // namespace rfdi
