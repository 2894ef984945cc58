#include "common/dds/outbox.h"

#include <algorithm>

namespace rfdi::dds {

Outbox::Outbox(size_t capacity) : capacity_(capacity), thread_([this] { run(); }) {}

Outbox::~Outbox() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
    give_up_ = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  }
  cv_.notify_one();
  thread_.join();
}

void Outbox::post(std::function<void()> write, bool droppable) {
  {
    std::lock_guard<std::mutex> l(mu_);
    if (queue_.size() >= capacity_) {
      auto it = std::find_if(queue_.begin(), queue_.end(), [](const Entry& e) { return e.droppable; });
      if (it != queue_.end()) {
        queue_.erase(it);
        ++dropped_;
      }
    }
    queue_.push_back({std::move(write), droppable});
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
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    cv_.wait(l, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopped, and everything written
    if (stop_ && std::chrono::steady_clock::now() > give_up_) {
      dropped_ += queue_.size();  // a writer still blocked: give up on the rest
      queue_.clear();
      return;
    }
    // One at a time, so that what is dropped while a write blocks is the oldest still waiting.
    Entry e = std::move(queue_.front());
    queue_.pop_front();
    l.unlock();
    const auto t0 = std::chrono::steady_clock::now();
    e.write();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    l.lock();
    longest_s_ = std::max(longest_s_, s);
  }
}

}  // namespace rfdi::dds
