// Writes to DDS from a thread of its own, in the order posted, so that the poster never waits on
// a writer. A Fast DDS 2.9 writer can block for a second: a shared-memory port whose lock a
// killed process still held makes every write to it wait out Fast DDS's 1 s lock timeout. The
// plant's realtime loop posts here, so it keeps stepping, and braking, through that.
// Bounded: when `capacity` writes are waiting, the oldest droppable one (a stream sample, a
// heartbeat: the next supersedes it) is dropped and counted; an event (an answer someone waits
// for) is never dropped.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace rfdi::dds {

class Outbox {
 public:
  explicit Outbox(size_t capacity);
  // Writes what is still queued, for at most 2 s (a writer may be blocked), then stops the thread.
  ~Outbox();
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;

  // Queues `write` (typically a DataWriter::write of a copied sample). Thread-safe, never blocks
  // on DDS.
  void post(std::function<void()> write, bool droppable = true);
  // Writes dropped because the queue was full.
  [[nodiscard]] uint64_t dropped() const;
  // The longest any write took, in seconds (a blocked writer shows here).
  [[nodiscard]] double longest_write_s() const;

 private:
  void run();

  const size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  struct Entry {
    std::function<void()> write;
    bool droppable;
  };
  std::deque<Entry> queue_;
  bool stop_ = false;
  std::chrono::steady_clock::time_point give_up_{};  // set by the destructor
  uint64_t dropped_ = 0;
  double longest_s_ = 0;
  std::thread thread_;
};

}  // namespace rfdi::dds
