// A service's DDS side: one participant, its topics, writers and readers, and one wait set that
// wakes the service loop when any reader has data or stop() is called (Fast DDS's hello_world
// shape). Profiles come from the XML file given at construction; every creation failure throws
// DdsError naming what could not be created. Not copyable or movable: it owns DDS entities.
#pragma once

#include <atomic>
#include <chrono>
#include <map>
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

namespace rfdi::dds {

namespace fdds = eprosima::fastdds::dds;

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Node {
 public:
  // Creates the participant for `domain` with the participant profile of `profile_file` ("" =
  // Fast DDS defaults, or whatever FASTRTPS_DEFAULT_PROFILES_FILE names), disabled: create every
  // topic, writer and reader, then enable(). Fast DDS 2.9's type-object registry is not safe
  // against its discovery thread building remote types while this thread registers ours, so no
  // discovery runs until every type is registered. `name` becomes the participant name.
  // `poll` > 0: see poll_every().
  Node(const std::string& name, int domain, const std::string& profile_file,
       std::chrono::nanoseconds poll = std::chrono::nanoseconds(0));
  ~Node();
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  // A writer of type T (a fastddsgen type; PubSub its PubSubType) on `topic` with `profile`.
  template <typename PubSub>
  fdds::DataWriter* writer(const std::string& topic, const std::string& profile) {
    return create_writer(register_topic<PubSub>(topic), profile);
  }
  // A reader; its data-available condition wakes wait().
  template <typename PubSub>
  fdds::DataReader* reader(const std::string& topic, const std::string& profile) {
    return create_reader(register_topic<PubSub>(topic), profile);
  }

  // Starts discovery and communication. Create no more entities after this.
  void enable();

  // Polling (construction with `poll` > 0) instead of waking on every sample: readers do not
  // wake wait(), which then sleeps at most `poll`. For services that need not answer within a
  // step (the recorder; the estimators in realtime mode): each wake-up costs tens of
  // microseconds on a small machine, and a poll drains every sample that came in since the last.

  // Blocks until a reader has data, stop() was called, or `timeout` passed.
  void wait(std::chrono::nanoseconds timeout);
  // Thread-safe; wakes wait().
  void stop();
  [[nodiscard]] bool stopped() const { return stop_.load(); }

  [[nodiscard]] static int matched(fdds::DataWriter* w);
  [[nodiscard]] static int matched(fdds::DataReader* r);

 private:
  template <typename PubSub>
  fdds::Topic* register_topic(const std::string& name) {
    auto it = topics_.find(name);
    if (it != topics_.end()) return it->second;
    fdds::TypeSupport type(new PubSub());
    if (type.register_type(participant_) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      throw DdsError("cannot register type " + type.get_type_name());
    }
    return topics_[name] = create_topic(name, type.get_type_name());
  }
  fdds::Topic* create_topic(const std::string& name, const std::string& type);
  fdds::DataWriter* create_writer(fdds::Topic* topic, const std::string& profile);
  fdds::DataReader* create_reader(fdds::Topic* topic, const std::string& profile);

  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, fdds::Topic*> topics_;
  std::vector<fdds::DataReader*> readers_;
  fdds::WaitSet waitset_;
  fdds::GuardCondition guard_;
  std::atomic<bool> stop_{false};
  std::chrono::nanoseconds poll_{0};
  bool have_profiles_ = false;
};

// Takes every sample waiting on `r`, calling on_sample(const T&) for each valid one.
// Returns how many were taken.
template <typename T, typename F>
int drain(fdds::DataReader* r, T& buffer, F&& on_sample) {
  fdds::SampleInfo info;
  int count = 0;
  while (r->take_next_sample(&buffer, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    ++count;
    on_sample(static_cast<const T&>(buffer));
  }
  return count;
}

}  // namespace rfdi::dds
