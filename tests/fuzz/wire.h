// The wire harness's input format, shared with make_wire_corpus: byte 0 picks the topic (mod
// kTopics), byte 1 the joint count (1 + b % 7), byte 2 the run's step count (kSteps[b % 4]); the
// rest is the sample as a DDS payload (4-byte encapsulation header, then CDR).
#pragma once

#include <array>
#include <cstdint>

#include "common/dds/translate.h"

namespace rfdi::fuzz {

// In the order of README "Topics".
enum Topic : uint8_t {
  kState, kTruth, kTorque, kResidual, kDetection, kSignature, kDiagnosis, kAccommodation,
  kStatus, kAlert, kAck, kInject, kInjected, kHealth, kTopics
};
inline constexpr std::array<int64_t, 4> kSteps{dds::kAnySteps, 1, 1000, 60000};
inline constexpr size_t kHeader = 3;

}  // namespace rfdi::fuzz
