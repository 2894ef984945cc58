#include "common/dds/outbox.h"

#include <chrono>

namespace rfdi::dds {

Outbox::Outbox(size_t capacity) : capacity_(capacity), thread_([this] { run(); }) {}

Outbox::~Outbox() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  thread_.join();
}

void Outbox::post(std::function<void()> write) {
  {
    std::lock_guard<std::mutex> l(mu_);
    if (queue_.size() >= capacity_) {
      queue_.pop_front();
      ++dropped_;
    }
    queue_.push_back(std::move(write));
  }
  cv_.notify_one();
}

uint64_t Outbox::dropped() const {
  std::lock_guard<std::mutex> l(mu_);
  return dropped_;
}

double Outbox::longest_write_s() const {
  std::lock_guard<std::mutex> l(mu_);
  return longest_s_;
}

void Outbox::run() {
  std::deque<std::function<void()>> batch;
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    cv_.wait(l, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopped, and everything written
    batch.swap(queue_);
    l.unlock();
    for (auto& write : batch) {
      const auto t0 = std::chrono::steady_clock::now();
      write();
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (s > longest_s_) {  // only this thread writes it; readers lock
        std::lock_guard<std::mutex> g(mu_);
        longest_s_ = s;
      }
    }
    batch.clear();
    l.lock();
  }
}

}  // namespace rfdi::dds
