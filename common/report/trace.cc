#include "common/report/trace.h"

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace rfdi {

TraceWriter::TraceWriter(const std::string& path, int n) : out_(path), f_(out_.stream()), n_(n) {
  std::fputs("t", f_);
  for (const char* col : {"q", "dq", "tau", "eps", "D", "zeta_hat", "zeta_hat_tau", "zeta",
                          "dq_true", "held", "brake", "class"}) {
    for (int i = 1; i <= n_; ++i) std::fprintf(f_, ",%s%d", col, i);
  }
  std::fputc('\n', f_);
}

TraceWriter::~TraceWriter() = default;

void TraceWriter::write(const TraceRow& v) {
  std::fprintf(f_, "%.3f", v.sample.t);
  auto put = [&](const Vec& x) {
    for (int i = 0; i < n_; ++i) std::fprintf(f_, ",%.9g", x[i]);
  };
  put(v.sample.q);
  put(v.sample.dq);
  put(v.command.tau);
  put(v.detection.eps);
  put(v.detection.dead_zone);
  put(v.signature.zeta_hat);
  put(v.signature.zeta_tau);
  put(v.truth.zeta);
  put(v.truth.dq);
  for (int i = 0; i < n_; ++i) std::fprintf(f_, ",%d", v.truth.held[i] ? 1 : 0);
  for (int i = 0; i < n_; ++i) std::fprintf(f_, ",%d", v.command.brake[i] ? 1 : 0);
  for (int i = 0; i < n_; ++i) {
    std::fprintf(f_, ",%s", std::string(fault_class_name(v.classes[i])).c_str());
  }
  std::fputc('\n', f_);
}

void TraceWriter::finish() {
  f_ = nullptr;
  out_.commit();
}

}  // namespace rfdi
