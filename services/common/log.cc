#include "services/common/log.h"

#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <time.h>

#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace rfdi {
namespace {

class JsonLinesSink : public spdlog::sinks::base_sink<std::mutex> {
 public:
  explicit JsonLinesSink(const std::string& path) {
    f_ = std::fopen(path.c_str(), "a");
    if (f_ == nullptr) throw std::runtime_error(path + ": cannot open the log file");
  }
  ~JsonLinesSink() override {
    if (f_ != nullptr) std::fclose(f_);
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& m) override {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    const auto wall = std::chrono::duration_cast<std::chrono::microseconds>(m.time.time_since_epoch());
    nlohmann::ordered_json j;
    j["time"] = static_cast<double>(wall.count()) * 1e-6;
    j["mono_ns"] = static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
    j["level"] = std::string(spdlog::level::to_string_view(m.level).data(),
                             spdlog::level::to_string_view(m.level).size());
    j["service"] = std::string(m.logger_name.data(), m.logger_name.size());
    j["msg"] = std::string(m.payload.data(), m.payload.size());
    const std::string line = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    std::fwrite(line.data(), 1, line.size(), f_);
    std::fflush(f_);
  }
  void flush_() override { std::fflush(f_); }

 private:
  FILE* f_ = nullptr;
};

}  // namespace

std::shared_ptr<spdlog::logger> make_logger(const std::string& service, const std::string& json_path) {
  std::vector<spdlog::sink_ptr> sinks;
  auto term = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  term->set_pattern("%H:%M:%S.%e %^%-5l%$ [%n] %v");
  sinks.push_back(term);
  if (!json_path.empty()) sinks.push_back(std::make_shared<JsonLinesSink>(json_path));
  auto log = std::make_shared<spdlog::logger>(service, sinks.begin(), sinks.end());
  log->set_level(spdlog::level::info);
  log->flush_on(spdlog::level::info);
  return log;
}

}  // namespace rfdi
