#include "common/dds/node.h"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include "common/dds/names.h"

namespace rfdi::dds {

using eprosima::fastrtps::types::ReturnCode_t;

Node::Node(const std::string& name, int domain, const std::string& profile_file,
           Dispatch dispatch)
    : dispatch_(dispatch) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantFactoryQos fqos;
  factory->get_qos(fqos);
  fqos.entity_factory().autoenable_created_entities = false;
  factory->set_qos(fqos);
  if (!profile_file.empty()) {
    if (factory->load_XML_profiles_file(profile_file) != ReturnCode_t::RETCODE_OK) {
      throw DdsError(profile_file + ": cannot load the Fast DDS XML profiles");
    }
    have_profiles_ = true;
  }
  fdds::DomainParticipantQos qos;
  if (have_profiles_) {
    if (factory->get_participant_qos_from_profile(profile::kParticipant, qos) !=
        ReturnCode_t::RETCODE_OK) {
      throw DdsError(profile_file + ": no participant profile '" + profile::kParticipant + "'");
    }
  } else {
    qos = factory->get_default_participant_qos();
  }
  qos.name(name);
  participant_ = factory->create_participant(domain, qos);
  if (participant_ == nullptr) {
    throw DdsError("cannot create a DDS participant on domain " + std::to_string(domain));
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    throw DdsError("cannot create a DDS publisher or subscriber");
  }
  waitset_.attach_condition(guard_);
}

Node::~Node() {
  if (dispatch_.kind == Dispatch::kWaitSet) {
    for (auto* r : readers_) waitset_.detach_condition(r->get_statuscondition());
  }
  waitset_.detach_condition(guard_);
  if (participant_ != nullptr) {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
}

fdds::Topic* Node::create_topic(const std::string& name, const std::string& type) {
  auto* t = participant_->create_topic(name, type, fdds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw DdsError("cannot create topic " + name);
  return t;
}

namespace {

enum class Kind { kStream, kEvent, kHealth };

Kind kind_of(const std::string& profile) {
  if (profile == profile::kHealthWriter || profile == profile::kHealthReader) return Kind::kHealth;
  if (profile == profile::kEventWriter || profile == profile::kEventReader) return Kind::kEvent;
  return Kind::kStream;
}

// The built-in QoS when no profile file is given: the meaning of deploy/dds/local.xml's profiles
// (events reliable and transient-local, one sample per instance; heartbeats best-effort, one
// per instance; streams reliable, 1 s of history).
template <typename Qos>
Qos builtin_qos(Qos qos, Kind kind) {
  const bool event = kind == Kind::kEvent;
  qos.reliability().kind =
      kind == Kind::kHealth ? fdds::BEST_EFFORT_RELIABILITY_QOS : fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = event ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = kind == Kind::kStream ? 1000 : 1;
  qos.data_sharing().off();
  if (kind != Kind::kStream) {
    qos.resource_limits().max_instances = 100000;
    qos.resource_limits().max_samples = 100000;
    qos.resource_limits().max_samples_per_instance = 1;
  }
  return qos;
}

}  // namespace

fdds::DataWriter* Node::create_writer(fdds::Topic* topic, const std::string& profile) {
  fdds::DataWriter* w =
      have_profiles_ ? publisher_->create_datawriter_with_profile(topic, profile)
                     : publisher_->create_datawriter(topic, builtin_qos(fdds::DATAWRITER_QOS_DEFAULT, kind_of(profile)));
  if (w == nullptr) {
    throw DdsError("cannot create a writer on " + topic->get_name() + " with profile '" + profile + "'");
  }
  return w;
}

fdds::DataReader* Node::create_reader(fdds::Topic* topic, const std::string& profile) {
  fdds::DataReader* r =
      have_profiles_ ? subscriber_->create_datareader_with_profile(topic, profile)
                     : subscriber_->create_datareader(topic, builtin_qos(fdds::DATAREADER_QOS_DEFAULT, kind_of(profile)));
  if (r == nullptr) {
    throw DdsError("cannot create a reader on " + topic->get_name() + " with profile '" + profile + "'");
  }
  if (dispatch_.kind == Dispatch::kWaitSet) {
    r->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
    waitset_.attach_condition(r->get_statuscondition());
  }
  readers_.push_back(r);
  return r;
}

void Node::enable() {
  if (participant_->enable() != ReturnCode_t::RETCODE_OK) {
    throw DdsError("cannot enable the DDS participant");
  }
}

namespace {

int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

namespace {

// Set on the thread running a Node's `once`: a sample that thread delivers to its own participant
// (its heartbeat, to its own health reader) calls kick() back on it, with once_mu_ already held.
thread_local bool t_in_once = false;

}  // namespace

void Node::run(const std::function<std::chrono::nanoseconds()>& once) {
  if (dispatch_.kind != Dispatch::kReceiveThread) {
    while (!stop_.load()) wait(once());
    return;
  }
  once_ = &once;
  for (auto* r : readers_) r->set_listener(&kick_, fdds::StatusMask::data_available());
  // However run() ends (stop(), or an exception from `once`), no receive thread calls `once`
  // afterwards: the listeners go, and a `once` still running finishes first.
  struct Detach {
    Node& n;
    ~Detach() {
      n.stop_.store(true);
      for (auto* r : n.readers_) r->set_listener(nullptr);
      std::lock_guard<std::mutex> l(n.once_mu_);
      n.once_ = nullptr;
    }
  } detach{*this};
  while (!stop_.load()) {
    const bool ran = kick();
    if (failed_.load()) std::rethrow_exception(failure_);
    const int64_t now = steady_ns();
    // Not run here (another thread is in it): that thread will move due_ns_; do not spin on a
    // due time it has not updated yet.
    const int64_t until = ran ? due_ns_.load() : std::max(due_ns_.load(), now + 1000000);
    sleeping_until_ns_.store(until);
    guard_.set_trigger_value(false);
    // A receive thread that moved due_ns_ earlier since it was read triggers the guard.
    if (due_ns_.load() < until && ran) continue;
    if (stop_.load()) break;
    wait(std::chrono::nanoseconds(std::max<int64_t>(0, until - steady_ns())));
  }
  if (failed_.load()) std::rethrow_exception(failure_);
}

bool Node::kick() {
  pending_.store(true);
  if (t_in_once) return false;  // this thread's own `once` runs again before it returns
  bool ran = false;
  while (pending_.load()) {
    std::unique_lock<std::mutex> l(once_mu_, std::try_to_lock);
    if (!l.owns_lock()) return ran;  // the thread that holds it sees pending_ after unlocking
    pending_.store(false);
    if (stop_.load() || once_ == nullptr) return ran;
    t_in_once = true;
    try {
      const int64_t due = steady_ns() + (*once_)().count();
      due_ns_.store(due);
      if (due < sleeping_until_ns_.load()) guard_.set_trigger_value(true);
    } catch (...) {
      // Handed to run()'s thread, which rethrows it (the service then exits 1, logged).
      if (!failed_.load()) {  // the first one; writers hold once_mu_, so one at a time
        failure_ = std::current_exception();
        failed_.store(true);
      }
      stop();
    }
    t_in_once = false;
    ran = true;
  }
  return ran;
}

void Node::wait(std::chrono::nanoseconds timeout) {
  if (stop_.load()) return;
  fdds::ConditionSeq active;
  if (dispatch_.kind == Dispatch::kPoll) timeout = std::min(timeout, dispatch_.poll);
  const auto ns = std::max<int64_t>(0, timeout.count());
  waitset_.wait(active, eprosima::fastrtps::Duration_t(static_cast<int32_t>(ns / 1000000000),
                                         static_cast<uint32_t>(ns % 1000000000)));
}

void Node::stop() {
  stop_.store(true);
  guard_.set_trigger_value(true);
}

int Node::matched(fdds::DataWriter* w) {
  fdds::PublicationMatchedStatus st;
  w->get_publication_matched_status(st);
  return st.current_count;
}

int Node::matched(fdds::DataReader* r) {
  fdds::SubscriptionMatchedStatus st;
  r->get_subscription_matched_status(st);
  return st.current_count;
}

}  // namespace rfdi::dds
