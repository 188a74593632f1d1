#include "formation/dds/entities.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "formation/dds/message_definitions.hpp"

namespace formation::dds {

namespace {

/// "typehash=RIHS01_...;": the USER_DATA rmw_cyclonedds (Iron and later) gives every reader and
/// writer of a topic (rmw_dds_common::encode_type_hash_for_user_data_qos), for the ROS 2 type whose
/// DDS name the idlc descriptor carries. Computed once per type.
const std::string& type_hash_user_data(const dds_topic_descriptor_t* descriptor) {
  static const std::map<std::string, std::string, std::less<>> kUserData = [] {
    std::map<std::string, std::string, std::less<>> user_data;
    for (const MessageType& type : message_types()) {
      user_data.emplace(std::string(type.dds_name), "typehash=" + type_hash(type.ros_name) + ";");
    }
    return user_data;
  }();
  const auto found = kUserData.find(std::string_view(descriptor->m_typename));
  if (found == kUserData.end()) {
    throw std::invalid_argument(std::string("DDS type ") + descriptor->m_typename +
                                " has no ROS 2 message definition (formation::dds::message_types())");
  }
  return found->second;
}

/// The QoS of `profile`, as rmw_cyclonedds builds it (create_readwrite_qos in rmw_node.cpp), plus the
/// XCDR1 representation that rmw_cyclonedds writes and reads and the type hash in USER_DATA.
std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> make_qos(QosProfile profile, bool reader,
                                                          const dds_topic_descriptor_t* descriptor,
                                                          const std::shared_ptr<RunVerdicts>& run, bool ignore_local) {
  std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> qos(dds_create_qos(), dds_delete_qos);
  dds_qset_writer_data_lifecycle(qos.get(), false);  // rmw_cyclonedds: no autodispose
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  switch (profile) {
    case QosProfile::ros_default:
      dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 10);
      dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_INFINITY);
      break;
    case QosProfile::ros_clock:
      dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_reliability(qos.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
      break;
    case QosProfile::latest_state:
      // Depth 10, not 1: another publisher on the topic (a flood, a ROS 2 tool) must not push the run's
      // own newest sample out before it is read; the nodes act on the newest of what they take.
      dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 10);
      dds_qset_reliability(qos.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
      break;
    case QosProfile::ros_discovery_info:
      // rmw_cyclonedds's rmw_context_impl_s::init: the subscription keeps all ("keyed topics =>
      // KEEP_LAST and depth 1" is a FIXME there: the type has no key).
      if (reader) {
        dds_qset_history(qos.get(), DDS_HISTORY_KEEP_ALL, 0);
      } else {
        dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1);
      }
      dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_INFINITY);
      dds_qset_durability(qos.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
      break;
  }
  dds_qset_liveliness(qos.get(), DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos.get(), 1, &xcdr1);
  if (reader && ignore_local) dds_qset_ignorelocal(qos.get(), DDS_IGNORELOCAL_PARTICIPANT);
  std::string user_data = type_hash_user_data(descriptor);
  if (run) user_data += std::string(kRunUserDataKey) + "=" + run->run() + ";";
  dds_qset_userdata(qos.get(), user_data.data(), user_data.size());
  return qos;
}

dds_entity_t make_participant(std::uint32_t domain) {
  std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> qos(dds_create_qos(), dds_delete_qos);
  // rmw_cyclonedds: the enclave, "/" unless ROS 2 security says otherwise.
  static constexpr std::string_view kEnclave = "enclave=/;";
  dds_qset_userdata(qos.get(), kEnclave.data(), kEnclave.size());
  return dds_create_participant(domain, qos.get(), nullptr);
}

dds_entity_t make_endpoint(Participant& participant, const std::string& topic, const dds_topic_descriptor_t* descriptor,
                           QosProfile profile, bool reader) {
  const dds_entity_t handle = participant.topic(topic, descriptor);
  const auto qos = make_qos(profile, reader, descriptor, participant.verdicts(),
                            !participant.hears_itself() && !shared_memory_requested());
  return reader ? dds_create_reader(participant.get(), handle, qos.get(), nullptr)
                : dds_create_writer(participant.get(), handle, qos.get(), nullptr);
}

}  // namespace

// Cyclone 0.10 gives an iceoryx subscriber only to a reader with ignorelocal none; a formation process reads
// its own topics only when it runs several robots (Participant::hear_itself), so otherwise only tests'
// shared participants see a difference.
bool shared_memory_requested() {
  static const bool requested = [] {
    const char* value = std::getenv("FORMATION_DDS_SHARED_MEMORY");
    return value != nullptr && std::string_view(value) == "1";
  }();
  return requested;
}

Gid gid_of(dds_entity_t entity) {
  dds_guid_t guid{};
  const dds_return_t result = dds_get_guid(entity, &guid);
  if (result < 0) throw DdsError("dds_get_guid", result);
  static_assert(sizeof guid.v == std::tuple_size_v<Gid>);
  Gid gid{};
  std::memcpy(gid.data(), guid.v, gid.size());
  return gid;
}

DdsError::DdsError(const std::string& what, dds_return_t code)
    : std::runtime_error(what + ": " + dds_strretcode(code)) {}

Entity::Entity(dds_entity_t handle, const std::string& what) : handle_(handle) {
  if (handle < 0) {
    handle_ = 0;
    throw DdsError(what, handle);
  }
}

Entity::~Entity() {
  if (handle_ > 0) static_cast<void>(dds_delete(handle_));
}

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    if (handle_ > 0) static_cast<void>(dds_delete(handle_));
    handle_ = std::exchange(other.handle_, 0);
  }
  return *this;
}

std::string to_string(QosProfile profile) { return enum_name<QosProfile>(kQosProfileNames, profile); }

void require_valid_run_id(std::string_view run, std::string_view source) {
  const bool valid = run.size() <= kMaxRunIdLength && std::all_of(run.begin(), run.end(), [](char c) {
                       return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
                     });
  if (!valid) {
    throw std::invalid_argument(std::string(source) + ": \"" + std::string(run.substr(0, kMaxRunIdLength)) +
                                (run.size() > kMaxRunIdLength ? "...\"" : "\"") + " is not a run id (at most " +
                                std::to_string(kMaxRunIdLength) + " letters, digits, '_' and '-')");
  }
}

std::optional<std::string> user_data_value(std::string_view user_data, std::string_view key) {
  while (!user_data.empty()) {
    const std::size_t end = std::min(user_data.find(';'), user_data.size());
    const std::string_view pair = user_data.substr(0, end);
    const std::size_t equals = pair.find('=');
    if (equals != std::string_view::npos && pair.substr(0, equals) == key) return std::string(pair.substr(equals + 1));
    user_data.remove_prefix(std::min(end + 1, user_data.size()));
  }
  return std::nullopt;
}

std::optional<bool> RunVerdicts::find(dds_instance_handle_t endpoint) const {
  const std::lock_guard lock(mutex_);
  const auto found = verdicts_.find(endpoint);
  if (found == verdicts_.end()) return std::nullopt;
  return found->second;
}

void RunVerdicts::set(dds_instance_handle_t endpoint, bool same_run) {
  const std::lock_guard lock(mutex_);
  verdicts_.emplace(endpoint, same_run);
}

namespace {

// Called by Cyclone's receive threads (under the reader history's lock: it must not call into DDS)
// before a sample enters a reader's history. A writer not decided on yet passes, and take_each decides.
bool keep_sample_of_run(const dds_sample_info_t* info, void* arg) {
  auto* filter = static_cast<RunTopicFilter*>(arg);
  if (info == nullptr || info->publication_handle == 0) return true;  // a write through this topic
  const std::optional<bool> same = filter->verdicts->find(info->publication_handle);
  if (!same || *same) return true;
  filter->other_run_samples.fetch_add(1, std::memory_order_relaxed);
  return false;
}

}  // namespace

bool RunFilter::same_run(dds_entity_t endpoint, bool is_reader, dds_instance_handle_t peer) const {
  if (const std::optional<bool> known = verdicts_->find(peer)) return *known;
  dds_builtintopic_endpoint_t* data =
      is_reader ? dds_get_matched_publication_data(endpoint, peer) : dds_get_matched_subscription_data(endpoint, peer);
  // No longer matched: nothing of it is to be used, and a later match is looked up again.
  if (data == nullptr) return false;
  void* value = nullptr;
  std::size_t size = 0;
  std::optional<std::string> peer_run;
  if (data->qos != nullptr && dds_qget_userdata(data->qos, &value, &size) && value != nullptr) {
    peer_run = user_data_value(std::string_view(static_cast<const char*>(value), size), kRunUserDataKey);
  }
  dds_free(value);
  dds_builtintopic_free_endpoint(data);
  const bool same = !peer_run || *peer_run == verdicts_->run();
  verdicts_->set(peer, same);
  return same;
}

void RunFilter::update(dds_entity_t reader) {
  if (!verdicts_) return;
  dds_subscription_matched_status_t status{};
  if (dds_get_subscription_matched_status(reader, &status) < 0 || status.total_count == matched_total_) return;
  matched_total_ = status.total_count;
  static_cast<void>(matched(reader, true));
}

bool RunFilter::accepts_sample(dds_entity_t reader, dds_instance_handle_t writer) {
  if (!verdicts_ || same_run(reader, true, writer)) return true;
  topic_->other_run_samples.fetch_add(1, std::memory_order_relaxed);
  return false;
}

std::uint32_t RunFilter::matched(dds_entity_t endpoint, bool is_reader) const {
  if (!verdicts_) {
    if (is_reader) {
      dds_subscription_matched_status_t status{};
      if (dds_get_subscription_matched_status(endpoint, &status) < 0) return 0;
      return status.current_count;
    }
    dds_publication_matched_status_t status{};
    if (dds_get_publication_matched_status(endpoint, &status) < 0) return 0;
    return status.current_count;
  }
  constexpr std::size_t kMaxPeers = 1024;
  std::vector<dds_instance_handle_t> peers(kMaxPeers);
  const dds_return_t count = is_reader ? dds_get_matched_publications(endpoint, peers.data(), peers.size())
                                       : dds_get_matched_subscriptions(endpoint, peers.data(), peers.size());
  if (count <= 0) return 0;
  std::uint32_t same = 0;
  for (std::size_t i = 0; i < std::min(static_cast<std::size_t>(count), peers.size()); ++i) {
    if (same_run(endpoint, is_reader, peers[i])) ++same;
  }
  return same;
}

std::optional<double> LinkSchedule::wait_left(std::int64_t now) {
  if (due_.empty()) return std::nullopt;
  const std::int64_t next = due_.top();
  if (next <= now) {
    due_.pop();
    return 0.0;
  }
  return static_cast<double>(next - now) * 1e-9;
}

Participant::Participant(std::uint32_t domain, std::optional<std::string> run, const LinkParams& link)
    : domain_(domain),
      verdicts_(run ? std::make_shared<RunVerdicts>(std::move(*run)) : nullptr),
      link_(link.enabled() ? std::optional(link) : std::nullopt),
      link_schedule_(link.enabled() ? std::make_shared<LinkSchedule>() : nullptr),
      participant_(make_participant(domain), "dds_create_participant(domain " + std::to_string(domain) + ")") {}

dds_entity_t Participant::topic(const std::string& name, const dds_topic_descriptor_t* descriptor) {
  const auto found = topics_.find(name);
  if (found != topics_.end()) return found->second.get();
  Entity created(dds_create_topic(participant_.get(), descriptor, name.c_str(), nullptr, nullptr),
                 "dds_create_topic(" + name + ")");
  const dds_entity_t handle = created.get();
  if (verdicts_) {
    // Before any reader of the topic exists, as Cyclone requires.
    auto filter = std::make_unique<RunTopicFilter>();
    filter->verdicts = verdicts_.get();
    dds_topic_filter spec{};
    spec.mode = DDS_TOPIC_FILTER_SAMPLEINFO_ARG;
    spec.f.sampleinfo_arg = keep_sample_of_run;
    spec.arg = filter.get();
    const dds_return_t result = dds_set_topic_filter_extended(handle, &spec);
    if (result < 0) throw DdsError("dds_set_topic_filter_extended(" + name + ")", result);
    filters_.emplace(name, std::move(filter));
  }
  topics_.emplace(name, std::move(created));
  return handle;
}

RunTopicFilter* Participant::topic_filter(const std::string& name) const {
  const auto found = filters_.find(name);
  return found == filters_.end() ? nullptr : found->second.get();
}

void Participant::announce_node(const std::string& name) {
  const bool valid = !name.empty() && name.size() <= 256 && !std::isdigit(static_cast<unsigned char>(name.front())) &&
                     std::all_of(name.begin(), name.end(),
                                 [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
  if (!valid) {
    throw std::invalid_argument("ROS 2 node name \"" + name +
                                "\": must be 1 to 256 letters, digits and '_', not starting with a digit");
  }
  for (const HostedNode& node : nodes_) {
    if (node.name == name) throw std::logic_error("participant already hosts node " + name);
  }
  nodes_.push_back({name, std::exchange(unclaimed_readers_, {}), std::exchange(unclaimed_writers_, {})});
  if (discovery_writer_.get() == 0) {
    discovery_writer_ = Entity(make_endpoint(*this, kDiscoveryInfoTopic, Descriptor<ParticipantEntitiesInfoMsg>::get(),
                                             QosProfile::ros_discovery_info, false),
                               std::string("dds_create_writer(") + kDiscoveryInfoTopic + ")");
  }
  publish_entities_info();
}

void Participant::add_endpoint(dds_entity_t endpoint, bool is_reader) {
  (is_reader ? unclaimed_readers_ : unclaimed_writers_).push_back(gid_of(endpoint));
}

void Participant::publish_entities_info() {
  // What rmw_dds_common::Context publishes for a participant: its GID and, for each node it hosts (one,
  // or several in a component container), the node's name, namespace and endpoint GIDs.
  const auto to_msg = [](const std::vector<Gid>& gids) {
    std::vector<rmw_dds_common_msg_dds__Gid_> msgs(gids.size());
    for (std::size_t i = 0; i < gids.size(); ++i) std::memcpy(msgs[i].data, gids[i].data(), gids[i].size());
    return msgs;
  };
  std::vector<std::vector<rmw_dds_common_msg_dds__Gid_>> readers;
  std::vector<std::vector<rmw_dds_common_msg_dds__Gid_>> writers;
  std::vector<rmw_dds_common_msg_dds__NodeEntitiesInfo_> nodes(nodes_.size());
  readers.reserve(nodes_.size());
  writers.reserve(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    auto& node = nodes[i];
    std::vector<rmw_dds_common_msg_dds__Gid_>& r = readers.emplace_back(to_msg(nodes_[i].readers));
    std::vector<rmw_dds_common_msg_dds__Gid_>& w = writers.emplace_back(to_msg(nodes_[i].writers));
    std::snprintf(node.node_namespace, sizeof node.node_namespace, "%s", "/");
    std::snprintf(node.node_name, sizeof node.node_name, "%s", nodes_[i].name.c_str());
    node.reader_gid_seq = {static_cast<std::uint32_t>(r.size()), static_cast<std::uint32_t>(r.size()), r.data(), false};
    node.writer_gid_seq = {static_cast<std::uint32_t>(w.size()), static_cast<std::uint32_t>(w.size()), w.data(), false};
  }
  ParticipantEntitiesInfoMsg info{};
  const Gid participant = gid_of(participant_.get());
  std::memcpy(info.gid.data, participant.data(), participant.size());
  info.node_entities_info_seq = {static_cast<std::uint32_t>(nodes.size()), static_cast<std::uint32_t>(nodes.size()),
                                 nodes.data(), false};
  const dds_return_t result = dds_write(discovery_writer_.get(), &info);
  if (result < 0) throw DdsError(std::string("dds_write(") + kDiscoveryInfoTopic + ")", result);
}

GuardCondition::GuardCondition(Participant& participant)
    : guard_(dds_create_guardcondition(participant.get()), "dds_create_guardcondition") {}

void GuardCondition::trigger() noexcept { static_cast<void>(dds_set_guardcondition(guard_.get(), true)); }

void GuardCondition::reset() noexcept { static_cast<void>(dds_set_guardcondition(guard_.get(), false)); }

WaitSet::WaitSet(Participant& participant)
    : waitset_(dds_create_waitset(participant.get()), "dds_create_waitset"), schedule_(participant.link_schedule()) {}

void WaitSet::attach(dds_entity_t condition) {
  const dds_return_t result = dds_waitset_attach(waitset_.get(), condition, condition);
  if (result < 0) throw DdsError("dds_waitset_attach", result);
}

bool WaitSet::wait(double seconds) {
  if (schedule_) {
    if (const std::optional<double> left = schedule_->wait_left(dds_time())) seconds = std::min(seconds, *left);
  }
  const auto timeout = static_cast<dds_duration_t>(std::llround(std::max(0.0, seconds) * 1e9));
  return dds_waitset_wait(waitset_.get(), nullptr, 0, timeout) > 0;
}

namespace detail {

dds_entity_t create_writer(Participant& participant, const std::string& topic, const dds_topic_descriptor_t* descriptor,
                           QosProfile profile) {
  const dds_entity_t writer = make_endpoint(participant, topic, descriptor, profile, false);
  if (writer > 0) participant.add_endpoint(writer, false);
  return writer;
}

dds_entity_t create_reader(Participant& participant, const std::string& topic, const dds_topic_descriptor_t* descriptor,
                           QosProfile profile) {
  const dds_entity_t reader = make_endpoint(participant, topic, descriptor, profile, true);
  if (reader > 0) participant.add_endpoint(reader, true);
  return reader;
}

}  // namespace detail

}  // namespace formation::dds
