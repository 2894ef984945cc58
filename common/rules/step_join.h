// Joining streams by step, in one place for the services that take steps off the wire
// (identifier: state + residual; supervisor: state + residual + signature; controller and
// detector: the state alone; the recorder, which must score steps that stay incomplete, keeps a
// ring of its own with the same rules). docs/design.md, "Timing".
//
// Which steps are taken (put()): a step of the run (0 <= k < steps), after the last one processed,
// not already held, and not implausibly far ahead: at most
//   from + 1 + rate * (time since from) + slack
// from the stream's newest sample or from the step the plant last said it was at (its
// heartbeat, set_reference()), whichever reaches further
// where rate is 1/dt when the plant is paced by the clock (realtime) and max_rate otherwise. A
// forged or corrupted step number far ahead would otherwise make the service skip every real step
// before it. Rejections say why; the caller counts them.
//
// Which step comes next (next()): the one after the last processed, once every stream has it.
// Each stream has one writer and arrives in order, so once every stream has passed a step that
// some stream lacks, that sample will never come (a reader that fell further behind than the
// writer's history, a stalled or restarted service): the join resynchronises to the earliest
// later step that is complete, and counts the steps it skipped. A stream more than the rings'
// capacity ahead of the last step processed makes the oldest steps be given up the same way.
//
// No allocation after construction.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <tuple>
#include <utility>

#include "common/util/step_ring.h"

namespace rfdi {

struct StepPace {
  int64_t steps = 0;      // the run's step count
  double rate = 0.0;      // steps/s the plant may go at: 1/dt paced, an upper bound otherwise
  int64_t slack = 0;      // steps allowed beyond that
};

// The most steps per second an unpaced (lockstep) run can make: measured in-process runs reach
// ~4e5 steps/s without any DDS; ten times that is far above any distributed run.
inline constexpr double kMaxUnpacedRate = 4e6;

template <typename... T>
class StepJoin {
 public:
  static constexpr size_t kStreams = sizeof...(T);

  StepJoin(StepPace pace, size_t capacity = 4096)
      : pace_(pace), rings_(make_rings(capacity, std::index_sequence_for<T...>{})), capacity_(capacity) {
    newest_.fill(-1);
    newest_at_.fill(0.0);
  }

  // Stream I's sample of step k, arrived at now_s (a steady clock, s): "" if taken, else why not.
  template <size_t I>
  std::string put(int64_t k, const std::tuple_element_t<I, std::tuple<T...>>& v, double now_s) {
    std::string why = check<I>(k, now_s);
    if (!why.empty()) return why;
    // More than the rings hold past the last step processed: the oldest steps are given up (a
    // stream that stopped for good must not stop the others being taken).
    if (k - last_ > static_cast<int64_t>(capacity_)) {
      const int64_t drop = k - static_cast<int64_t>(capacity_);
      skipped_ += drop - last_;
      ++gaps_;
      last_gap_from_ = last_ + 1;
      done(drop);
    }
    std::get<I>(rings_).put(k) = v;
    if (k > newest_[I]) {
      newest_[I] = k;
      newest_at_[I] = now_s;
    }
    return {};
  }

  // Why step k of stream I would not be taken now ("" if it would).
  template <size_t I>
  [[nodiscard]] std::string check(int64_t k, double now_s) const {
    if (k < 0 || k >= pace_.steps) {
      return "step " + std::to_string(k) + " outside the run (0.." + std::to_string(pace_.steps - 1) + ")";
    }
    if (k <= last_) return "step " + std::to_string(k) + " already past (last " + std::to_string(last_) + ")";
    if (std::get<I>(rings_).has(k)) return "a second sample of step " + std::to_string(k);
    // The furthest step plausible by now, from the stream's newest sample and from where the
    // plant said the run was (a reader that stalled takes its newest sample late: its arrival
    // time alone would make the steps the plant took meanwhile look implausible).
    double limit = -1.0;
    const auto reach = [&](int64_t from, double at) {
      const double since = std::max(0.0, now_s - at);
      limit = std::max(limit, static_cast<double>(from) + 1.0 + pace_.rate * since +
                                  static_cast<double>(pace_.slack));
    };
    if (newest_[I] >= 0) reach(newest_[I], newest_at_[I]);
    if (reference_ >= 0) reach(reference_, reference_at_);
    if (limit >= 0.0 && static_cast<double>(k) > limit) {
      return "step " + std::to_string(k) + " is implausibly far ahead (newest " +
             std::to_string(std::max(newest_[I], reference_)) + ", at most " +
             std::to_string(static_cast<int64_t>(limit)) + " by now)";
    }
    return {};
  }

  // Where the run is, from a trusted source (the plant's heartbeat, its pid and participant bound),
  // at now_s: step k. Lets a stream that has delivered nothing yet (a service joining a running
  // system), or whose reader stalled, take the steps the plant has made meanwhile.
  void set_reference(int64_t k, double now_s) {
    reference_ = k;
    reference_at_ = now_s;
  }

  // The next step to process, or -1 if none is ready yet (see the header comment).
  int64_t next() {
    const int64_t k = last_ + 1;
    if (complete(k)) return k;
    int64_t passed = std::numeric_limits<int64_t>::max();
    for (int64_t n : newest_) passed = std::min(passed, n);
    if (passed <= k) return -1;
    for (int64_t j = k + 1; j <= passed; ++j) {
      if (complete(j)) {
        skipped_ += j - k;
        ++gaps_;
        last_gap_from_ = k;
        return j;
      }
    }
    return -1;
  }

  // Stream I's sample of step k, or null.
  template <size_t I>
  [[nodiscard]] const std::tuple_element_t<I, std::tuple<T...>>* find(int64_t k) const {
    return std::get<I>(rings_).get(k);
  }
  template <size_t I>
  [[nodiscard]] const std::tuple_element_t<I, std::tuple<T...>>& get(int64_t k) const {
    return *std::get<I>(rings_).get(k);
  }

  // Step k is processed (or given up): everything up to it is forgotten.
  void done(int64_t k) {
    for (int64_t j = std::max<int64_t>(last_ + 1, k - static_cast<int64_t>(capacity_) + 1); j <= k; ++j) {
      erase_all(j, std::index_sequence_for<T...>{});
    }
    last_ = std::max(last_, k);
  }

  [[nodiscard]] int64_t last() const { return last_; }
  // The newest step stream I has delivered (-1: none).
  [[nodiscard]] int64_t newest(size_t i) const { return newest_[i]; }
  [[nodiscard]] int64_t newest_any() const { return *std::max_element(newest_.begin(), newest_.end()); }
  // Steps skipped by resynchronisation, and how many times it happened.
  [[nodiscard]] int64_t skipped() const { return skipped_; }
  [[nodiscard]] int64_t gaps() const { return gaps_; }
  // The first step of the last gap (-1: none yet).
  [[nodiscard]] int64_t last_gap_from() const { return last_gap_from_; }

 private:
  template <size_t... I>
  static std::tuple<StepRing<T>...> make_rings(size_t capacity, std::index_sequence<I...>) {
    return std::tuple<StepRing<T>...>(((void)I, StepRing<T>(capacity))...);
  }
  [[nodiscard]] bool complete(int64_t k) const {
    return complete_all(k, std::index_sequence_for<T...>{});
  }
  template <size_t... I>
  [[nodiscard]] bool complete_all(int64_t k, std::index_sequence<I...>) const {
    return (std::get<I>(rings_).has(k) && ...);
  }
  template <size_t... I>
  void erase_all(int64_t k, std::index_sequence<I...>) {
    (std::get<I>(rings_).erase(k), ...);
  }

  StepPace pace_;
  std::tuple<StepRing<T>...> rings_;
  size_t capacity_;
  std::array<int64_t, kStreams> newest_{};
  std::array<double, kStreams> newest_at_{};
  int64_t reference_ = -1;
  double reference_at_ = 0.0;
  int64_t last_ = -1;
  int64_t skipped_ = 0, gaps_ = 0, last_gap_from_ = -1;
};

// The pace of a run's streams (realtime: paced by the clock at 1/dt).
[[nodiscard]] inline StepPace step_pace(int64_t steps, double dt, bool paced) {
  // Slack: 20 ms of steps, for the jitter between the plant's clock and the reader's.
  return StepPace{steps, paced ? 1.0 / dt : kMaxUnpacedRate,
                  static_cast<int64_t>(std::ceil(0.02 / dt))};
}

}  // namespace rfdi
