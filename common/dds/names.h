// Names in one place: the topics of README "Topics", the services, and the XML profile names
// every service asks for (deploy/dds/local.xml and udp.xml define them; QoS lives there).
#pragma once

#include <array>
#include <string_view>

namespace rfdi::dds {

namespace topic {
inline constexpr const char* kState = "rfdi/plant/state";
inline constexpr const char* kTruth = "rfdi/plant/truth";
inline constexpr const char* kInject = "rfdi/plant/inject";
inline constexpr const char* kInjected = "rfdi/plant/injected";
inline constexpr const char* kTorque = "rfdi/control/torque";
inline constexpr const char* kResidual = "rfdi/detector/residual";
inline constexpr const char* kDetection = "rfdi/detector/detection";
inline constexpr const char* kSignature = "rfdi/identifier/signature";
inline constexpr const char* kDiagnosis = "rfdi/supervisor/diagnosis";
inline constexpr const char* kAccommodation = "rfdi/supervisor/accommodation";
inline constexpr const char* kStatus = "rfdi/supervisor/status";
inline constexpr const char* kAlert = "rfdi/supervisor/alert";
inline constexpr const char* kAck = "rfdi/operator/ack";
inline constexpr const char* kHealth = "rfdi/health";
}  // namespace topic

// A recording recorder's participant says so in its user data: this prefix, then the topics it
// records, comma-separated. Commands (rfdi inject, rfdi ack) read it to know whom to wait for.
inline constexpr const char* kRecordsPrefix = "rfdi-records:";

// Profile names: every profile file rfdi loads defines them (deploy/dds/local.xml, compiled in as
// the default, and udp.xml); a file without one is an error naming the profile.
namespace profile {
inline constexpr const char* kParticipant = "rfdi_participant";
inline constexpr const char* kStreamWriter = "stream_writer";
inline constexpr const char* kStreamReader = "stream_reader";
inline constexpr const char* kRealtimeStreamReader = "realtime_stream_reader";
inline constexpr const char* kStateWriter = "state_writer";
inline constexpr const char* kStateWatchReader = "state_watch_reader";
inline constexpr const char* kEventWriter = "event_writer";
inline constexpr const char* kEventReader = "event_reader";
inline constexpr const char* kHealthWriter = "health_writer";
inline constexpr const char* kHealthReader = "health_reader";
}  // namespace profile

// The services, as named on rfdi/health, in alerts and by `rfdi run`.
namespace service {
inline constexpr const char* kPlant = "plant";
inline constexpr const char* kController = "controller";
inline constexpr const char* kDetector = "detector";
inline constexpr const char* kIdentifier = "identifier";
inline constexpr const char* kSupervisor = "supervisor";
inline constexpr const char* kRecorder = "recorder";
inline constexpr std::array<const char*, 6> kAll = {kPlant,      kController, kDetector,
                                                    kIdentifier, kSupervisor, kRecorder};
}  // namespace service

// Readers each stream must have matched before the plant starts a run (volatile streams lose
// what is written before a reader matches). Tools may add readers; these are the minimum.
namespace readers {
inline constexpr int kState = 5;      // controller, detector, identifier, supervisor, recorder
inline constexpr int kTruth = 1;      // recorder
inline constexpr int kTorque = 2;     // plant, recorder
inline constexpr int kResidual = 3;   // identifier, supervisor, recorder
inline constexpr int kSignature = 2;  // supervisor, recorder
inline constexpr int kStatus = 2;     // controller, recorder (lockstep; nobody in realtime)
}  // namespace readers

// Writers of the alert topic in a whole system: the supervisor, the controller (for a lost
// supervisor) and the plant (its watchdog).
namespace writers {
inline constexpr int kAlert = 3;
}  // namespace writers

// Alert ids: the supervisor counts from 1; the controller (raising an alert when the supervisor
// is lost) from kControllerAlertBase + 1, so the two never collide.
inline constexpr unsigned long long kControllerAlertBase = 1000000;

}  // namespace rfdi::dds
