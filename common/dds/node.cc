#include "common/dds/node.h"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include "common/dds/names.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <set>

namespace rfdi {
extern const char* const kDefaultProfileXml;  // generated from deploy/dds/local.xml
extern const char* const kSecureProfileXml;   // generated from deploy/dds/secure.xml
}  // namespace rfdi

namespace rfdi::dds {

using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// The file a Node made with `profile_file` loads: that one, else FASTRTPS_DEFAULT_PROFILES_FILE
// (which Fast DDS has loaded itself; loading it again is a no-op), else "" for the built-in one.
std::string profile_path(const std::string& profile_file) {
  if (!profile_file.empty()) return profile_file;
  const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE");
  return env != nullptr && *env != '\0' ? env : "";
}

// Loads the profiles once per process for each source; Fast DDS refuses a second definition of a
// profile name, so two different sources in one process are an error (named by the caller).
// With `secure` (DDS Security on), the built-in one is deploy/dds/secure.xml.
void load_profiles(const std::string& path, bool secure) {
  static std::mutex mu;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mu);
  const std::string key = path.empty() && secure ? "\n(secure)" : path;
  if (loaded.count(key) != 0) return;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (path.empty()) {
    const std::string xml = secure ? kSecureProfileXml : kDefaultProfileXml;
    if (factory->load_XML_profiles_string(xml.c_str(), xml.size()) != ReturnCode_t::RETCODE_OK) {
      throw DdsError(Node::profile_source(path, secure) + " did not load");
    }
  } else {
    if (access(path.c_str(), R_OK) != 0) {
      throw DdsError(path + ": cannot read the Fast DDS profile file (" + std::strerror(errno) + ")");
    }
    if (factory->load_XML_profiles_file(path) != ReturnCode_t::RETCODE_OK) {
      throw DdsError(path + ": not a Fast DDS XML profile file, or one whose profiles another "
                     "source in this process already defined");
    }
  }
  loaded.insert(key);
}

// Whether participants of `qos` talk through shared memory (a user transport, or the built-in
// ones, which include it).
bool uses_shared_memory(const fdds::DomainParticipantQos& qos) {
  if (qos.transport().use_builtin_transports) return true;
  for (const auto& t : qos.transport().user_transports) {
    if (std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(t)) return true;
  }
  return false;
}

// The participant id for a participant of `qos` on `domain` that takes over no other's
// shared-memory ports. Fast DDS, left to choose, starts from id 0 and moves its ports on past
// those a live process holds, so it ends on the first whose ports no live process holds, which
// after a kill is the dead participant's: its port files are still there, with the dead reader's
// queue in them, and the running writers kept sending to them the old way for about
// 0.6 s more, so a restarted service received nothing that long (README "Measured"). Taken here:
// the lowest id with no port file at all, unicast metatraffic and user traffic, among the first
// 32 (the unicast discovery ranges of the profiles). Two processes starting at once may take the
// same id; the second finds the ports held and Fast DDS moves it on to the next, as it does
// itself. -1 (Fast DDS chooses) if all 32 have files or were taken.
int fresh_participant_id(const fdds::DomainParticipantQos& qos, int domain) {
  // And none this process took already (its ports may not be open yet: Fast DDS refuses a second
  // participant of one id in a process).
  static std::mutex mu;
  static std::set<uint32_t> taken;  // Fast DDS keeps one set of ids per process, whatever the domain
  std::lock_guard<std::mutex> lock(mu);
  const auto& port = qos.wire_protocol().port;
  const auto exists = [](uint32_t p) {
    struct stat st {};
    return stat(("/dev/shm/fastrtps_port" + std::to_string(p)).c_str(), &st) == 0;
  };
  for (uint32_t id = 0; id < 32; ++id) {
    const uint32_t base = port.portBase + port.domainIDGain * static_cast<uint32_t>(domain) +
                          port.participantIDGain * id;
    if (taken.count(id) == 0 && !exists(base + port.offsetd1) && !exists(base + port.offsetd3)) {
      taken.insert(id);
      return static_cast<int>(id);
    }
  }
  return -1;
}

}  // namespace

std::string Node::profile_source(const std::string& profile_file, bool secure) {
  const std::string path = profile_path(profile_file);
  if (!path.empty()) return path;
  return secure ? "the built-in secure profile (deploy/dds/secure.xml)"
                : "the built-in default profile (deploy/dds/local.xml)";
}

Node::Node(const std::string& name, int domain, const std::string& profile_file,
           Dispatch dispatch, const Security& security)
    : security_(security), dispatch_(dispatch) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantFactoryQos fqos;
  factory->get_qos(fqos);
  fqos.entity_factory().autoenable_created_entities = false;
  factory->set_qos(fqos);
  const std::string path = profile_path(profile_file);
  load_profiles(path, security.on());
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(profile::kParticipant, qos) !=
      ReturnCode_t::RETCODE_OK) {
    throw DdsError(profile_source(profile_file, security.on()) + ": no participant profile '" +
                   profile::kParticipant + "'");
  }
  qos.name(name);
  if (qos.wire_protocol().participant_id < 0 && uses_shared_memory(qos)) {
    qos.wire_protocol().participant_id = fresh_participant_id(qos, domain);
  }
  if (security.on()) apply_security(security, qos);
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

fdds::DataWriter* Node::create_writer(fdds::Topic* topic, const std::string& profile) {
  fdds::DataWriter* w =
      publisher_->create_datawriter_with_profile(topic, profile);
  if (w == nullptr) {
    throw DdsError("cannot create a writer on " + topic->get_name() + " with profile '" + profile + "'");
  }
  writers_.push_back(w);
  return w;
}

fdds::DataReader* Node::create_reader(fdds::Topic* topic, const std::string& profile,
                                     bool best_effort) {
  fdds::DataReader* r = nullptr;
  if (!best_effort) {
    r = subscriber_->create_datareader_with_profile(topic, profile);
  } else {
    fdds::DataReaderQos qos;
    if (subscriber_->get_datareader_qos_from_profile(profile, qos) == ReturnCode_t::RETCODE_OK) {
      qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
      r = subscriber_->create_datareader(topic, qos);
    }
  }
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

void Node::set_user_data(const std::string& text) {
  fdds::DomainParticipantQos q = participant_->get_qos();
  q.user_data().data_vec(std::vector<eprosima::fastrtps::rtps::octet>(text.begin(), text.end()));
  if (participant_->set_qos(q) != ReturnCode_t::RETCODE_OK) {
    throw DdsError("cannot set the DDS participant's user data");
  }
}

void Node::enable() {
  const std::string as =
      security_.on() ? " as identity '" + security_.identity + "' of " + security_.dir : "";
  if (participant_->enable() != ReturnCode_t::RETCODE_OK) {
    throw DdsError("cannot enable the DDS participant" + as +
                   (security_.on() ? " (its certificate, permissions or the governance do not "
                                     "verify against the directory's CAs, or have expired)"
                                   : ""));
  }
  // Fast DDS enables the participant's endpoints with it and says nothing of one that failed:
  // under access control, an endpoint the permissions do not grant stays disabled and would
  // neither send nor receive.
  std::string refused;
  for (auto* w : writers_) {
    if (!w->is_enabled()) refused += (refused.empty() ? "" : ", ") + ("write " + w->get_topic()->get_name());
  }
  for (auto* r : readers_) {
    if (!r->is_enabled()) {
      refused += (refused.empty() ? "" : ", ") + ("read " + r->get_topicdescription()->get_name());
    }
  }
  if (!refused.empty()) {
    if (!security_.on()) throw DdsError("cannot " + refused);
    throw DdsError("not permitted: " + refused + " (identity '" + security_.identity + "' of " +
                   security_.dir + ": its permissions do not grant it)");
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
