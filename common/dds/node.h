// A service's DDS side: one participant, its topics, writers and readers, and the service loop
// (run()): its work woken by a wait set, by a poll period, or run in Fast DDS's receive thread as
// samples arrive. Profiles come from the XML file given at construction; every creation failure
// throws DdsError naming what could not be created. Not copyable or movable: it owns DDS
// entities.
#pragma once

#include <atomic>
#include <chrono>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "common/dds/peer_watch.h"
#include "common/dds/security.h"

namespace rfdi::dds {

namespace fdds = eprosima::fastdds::dds;

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// How run() wakes the service's work.
struct Dispatch {
  enum Kind {
    kWaitSet,        // this thread, woken by a wait set on every reader (and stop())
    kPoll,           // this thread, every `poll`: drains whatever came in since the last
    kReceiveThread,  // Fast DDS's receive thread, as each sample arrives; this thread only
                     // for the timeouts
  };
  Kind kind = kWaitSet;
  std::chrono::nanoseconds poll{0};

  static Dispatch wait_set() { return {kWaitSet, {}}; }
  static Dispatch poll_every(std::chrono::nanoseconds p) { return {kPoll, p}; }
  static Dispatch receive_thread() { return {kReceiveThread, {}}; }
};

class Node {
 public:
  // Creates the participant for `domain` with the profiles of `profile_file` ("" = the file
  // FASTRTPS_DEFAULT_PROFILES_FILE names if set, else rfdi's default profile, deploy/dds/local.xml
  // as compiled in: see profile_source()), disabled: create every
  // topic, writer and reader, then enable(). Fast DDS 2.9's type-object registry is not safe
  // against its discovery thread building remote types while this thread registers ours, so no
  // discovery runs until every type is registered. `name` becomes the participant name.
  // With `security` on, the participant authenticates as security.identity and is bound by its
  // permissions (common/dds/security.h); a credentials file missing or unreadable throws
  // SecurityError before anything is created. Its built-in profile is then deploy/dds/secure.xml
  // (discovery over loopback unicast: README "Closed to strangers: DDS Security").
  Node(const std::string& name, int domain, const std::string& profile_file,
       Dispatch dispatch = Dispatch::wait_set(), const Security& security = {});
  ~Node();
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  // A writer of type T (a fastddsgen type; PubSub its PubSubType) on `topic` with `profile`.
  template <typename PubSub>
  fdds::DataWriter* writer(const std::string& topic, const std::string& profile) {
    return create_writer(register_topic<PubSub>(topic), profile);
  }
  // A reader; its data wakes the loop (see Dispatch).
  template <typename PubSub>
  fdds::DataReader* reader(const std::string& topic, const std::string& profile) {
    return create_reader(register_topic<PubSub>(topic), profile);
  }
  // A reader with `profile`'s QoS made best-effort: for tools that watch a stream (rfdi echo)
  // without holding its writer back.
  template <typename PubSub>
  fdds::DataReader* watching_reader(const std::string& topic, const std::string& profile) {
    return create_reader(register_topic<PubSub>(topic), profile, true);
  }
  // The participant, for tools that listen to discovery (rfdi topics): set a listener before
  // enable() to see every participant and endpoint.
  [[nodiscard]] fdds::DomainParticipant* participant() { return participant_; }

  // Sets the participant's user data (announced with it in discovery, before any endpoint):
  // before enable().
  void set_user_data(const std::string& text);

  // Starts discovery and communication. Create no more entities after this.
  // Throws DdsError if a writer or reader did not come up with it: with security, the one
  // the identity's permissions do not allow (Fast DDS leaves it disabled), named.
  void enable();

  // The service loop, until stop(): `once` takes what the readers hold, does the work, and
  // returns how long it may wait before it must run again (a heartbeat due, a watch). It runs
  // when a reader has data (at once, or at the next poll) and when that time is up; never on two
  // threads at a time, and never after run() returns.
  // With Dispatch::kReceiveThread it runs in Fast DDS's receive thread, which saves handing
  // each sample over to this thread: a wake-up of a second thread costs tens of microseconds on
  // a small virtual machine (the ping-pong bench measures both). A receive thread that finds
  // `once` running elsewhere does not wait for it (the reader's own lock is held then, and the
  // other thread may need it); it leaves a note that makes that thread run `once` again.
  void run(const std::function<std::chrono::nanoseconds()>& once);

  // For loops of their own (the plant): blocks until a reader has data, stop() was called, or
  // `timeout` passed (at most the poll period). With Dispatch::kReceiveThread readers do not
  // wake it: it sleeps until stop() or the timeout.
  void wait(std::chrono::nanoseconds timeout);
  // Thread-safe; wakes wait() and ends run().
  void stop();
  [[nodiscard]] bool stopped() const { return stop_.load(); }

  // Where the profiles of a Node made with `profile_file` come from, as said to users: the file,
  // or "the built-in default profile" (with `secure`, DDS Security on: the built-in secure one).
  [[nodiscard]] static std::string profile_source(const std::string& profile_file, bool secure = false);

  [[nodiscard]] static int matched(fdds::DataWriter* w);
  [[nodiscard]] static int matched(fdds::DataReader* r);

 private:
  template <typename PubSub>
  fdds::Topic* register_topic(const std::string& name) {
    auto it = topics_.find(name);
    if (it != topics_.end()) return it->second;
    fdds::TypeSupport type(new PubSub());
    // XTypes TypeInformation as Fast DDS 2.9 writes it is not what XTypes 1.3 readers parse:
    // Cyclone DDS 0.10 rejects every endpoint that announces it ("pid 75 (TYPE_INFORMATION)
    // invalid"). The legacy type object (PID_TYPE_OBJECT_V1), which Fast DDS's own tools read and
    // other vendors ignore, is still announced. README "Watching rfdi with DDS tools".
    type->auto_fill_type_information(false);
    if (type.register_type(participant_) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      throw DdsError("cannot register type " + type.get_type_name());
    }
    return topics_[name] = create_topic(name, type.get_type_name());
  }
  class Kick : public fdds::DataReaderListener {
   public:
    explicit Kick(Node& n) : node_(n) {}
    void on_data_available(fdds::DataReader*) override { node_.kick(); }

   private:
    Node& node_;
  };
  // Runs once_ unless another thread is running it; then makes that thread run it again.
  // True if it ran once_ here.
  bool kick();

  fdds::Topic* create_topic(const std::string& name, const std::string& type);
  fdds::DataWriter* create_writer(fdds::Topic* topic, const std::string& profile);
  fdds::DataReader* create_reader(fdds::Topic* topic, const std::string& profile,
                                  bool best_effort = false);

  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, fdds::Topic*> topics_;
  std::vector<fdds::DataReader*> readers_;  // with Dispatch::kWaitSet, attached to the wait set
  std::vector<fdds::DataWriter*> writers_;
  Security security_;
  fdds::WaitSet waitset_;
  fdds::GuardCondition guard_;
  std::atomic<bool> stop_{false};
  Dispatch dispatch_;
  // kReceiveThread: the loop's work, who runs it, and when it must next run (steady-clock ns).
  Kick kick_{*this};
  const std::function<std::chrono::nanoseconds()>* once_ = nullptr;
  std::mutex once_mu_;
  std::atomic<bool> pending_{false};
  std::atomic<int64_t> due_ns_{0};
  std::atomic<int64_t> sleeping_until_ns_{0};
  std::exception_ptr failure_;  // thrown by once_ in a receive thread; set before failed_
  std::atomic<bool> failed_{false};
};

// The participant that wrote a sample (the GUID prefix of its publication handle).
inline ParticipantId participant_of(const fdds::SampleInfo& info) {
  ParticipantId id{};
  for (size_t i = 0; i < id.size(); ++i) id[i] = info.publication_handle.value[i];
  return id;
}

// Samples whose bytes the generated code could not decode (Fast CDR throws out of
// take_next_sample, e.g. on a boolean byte other than 0 or 1): counted, never delivered.
inline std::atomic<uint64_t>& undecodable_samples() {
  static std::atomic<uint64_t> n{0};
  return n;
}

// Takes every sample waiting on `r`, calling on_sample(const T&, const SampleInfo&) for each
// valid one. Returns how many were taken.
template <typename T, typename F>
int drain_info(fdds::DataReader* r, T& buffer, F&& on_sample) {
  fdds::SampleInfo info;
  int count = 0;
  for (int undecodable = 0; undecodable < 64;) {
    try {
      if (r->take_next_sample(&buffer, &info) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) break;
    } catch (const std::exception&) {
      ++undecodable_samples();
      ++undecodable;  // bounded: a sample that keeps throwing cannot hold the loop
      continue;
    }
    if (!info.valid_data) continue;
    ++count;
    on_sample(static_cast<const T&>(buffer), static_cast<const fdds::SampleInfo&>(info));
  }
  return count;
}

// Takes every sample waiting on `r`, calling on_sample(const T&) for each valid one.
// Returns how many were taken.
template <typename T, typename F>
int drain(fdds::DataReader* r, T& buffer, F&& on_sample) {
  return drain_info(r, buffer, [&](const T& m, const fdds::SampleInfo&) { on_sample(m); });
}

}  // namespace rfdi::dds
