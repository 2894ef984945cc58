// A fixed ring of per-step slots, indexed by step k: how the services join streams that arrive
// in any order (state k, residual k, ...). A slot is overwritten by the step `capacity` later.
// No allocation after construction.
#pragma once

#include <cstdint>
#include <vector>

namespace rfdi {

template <typename T>
class StepRing {
 public:
  explicit StepRing(size_t capacity = 4096) : slots_(capacity), steps_(capacity, -1) {}
  // The slot of step k, claimed for k (its previous content is left for the caller to overwrite).
  T& put(int64_t k) {
    const size_t i = index(k);
    steps_[i] = k;
    return slots_[i];
  }
  [[nodiscard]] const T* get(int64_t k) const {
    const size_t i = index(k);
    return steps_[i] == k ? &slots_[i] : nullptr;
  }
  [[nodiscard]] bool has(int64_t k) const { return k >= 0 && steps_[index(k)] == k; }
  void erase(int64_t k) {
    const size_t i = index(k);
    if (steps_[i] == k) steps_[i] = -1;
  }

 private:
  [[nodiscard]] size_t index(int64_t k) const { return static_cast<size_t>(k) % slots_.size(); }
  std::vector<T> slots_;
  std::vector<int64_t> steps_;
};

}  // namespace rfdi
