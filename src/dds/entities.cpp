#include "formation/dds/entities.hpp"

#include <cmath>

namespace formation::dds {

namespace {

/// The QoS of `profile`, as rmw_cyclonedds builds it (create_readwrite_qos in rmw_node.cpp), plus the
/// XCDR1 representation that rmw_cyclonedds writes and reads.
dds_qos_t* make_qos(QosProfile profile, bool reader) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_writer_data_lifecycle(qos, false);  // rmw_cyclonedds: no autodispose
  switch (profile) {
    case QosProfile::ros_default:
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 10);
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_INFINITY);
      break;
    case QosProfile::ros_clock:
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
      break;
  }
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_liveliness(qos, DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos, 1, &xcdr1);
  if (reader) dds_qset_ignorelocal(qos, DDS_IGNORELOCAL_PARTICIPANT);
  return qos;
}

}  // namespace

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

std::string to_string(QosProfile profile) {
  switch (profile) {
    case QosProfile::ros_default: return "reliable, volatile, keep last 10 (ROS 2 default)";
    case QosProfile::ros_clock: return "best effort, volatile, keep last 1 (ROS 2 ClockQoS)";
  }
  return "unknown";
}

Participant::Participant(std::uint32_t domain)
    : domain_(domain),
      participant_(dds_create_participant(domain, nullptr, nullptr),
                   "dds_create_participant(domain " + std::to_string(domain) + ")") {}

dds_entity_t Participant::topic(const std::string& name, const dds_topic_descriptor_t* descriptor) {
  const auto found = topics_.find(name);
  if (found != topics_.end()) return found->second.get();
  Entity created(dds_create_topic(participant_.get(), descriptor, name.c_str(), nullptr, nullptr),
                 "dds_create_topic(" + name + ")");
  const dds_entity_t handle = created.get();
  topics_.emplace(name, std::move(created));
  return handle;
}

WaitSet::WaitSet(Participant& participant)
    : waitset_(dds_create_waitset(participant.get()), "dds_create_waitset") {}

void WaitSet::attach(dds_entity_t condition) {
  const dds_return_t result = dds_waitset_attach(waitset_.get(), condition, condition);
  if (result < 0) throw DdsError("dds_waitset_attach", result);
}

bool WaitSet::wait(double seconds) {
  const auto timeout = static_cast<dds_duration_t>(std::llround(std::max(0.0, seconds) * 1e9));
  return dds_waitset_wait(waitset_.get(), nullptr, 0, timeout) > 0;
}

namespace detail {

dds_entity_t create_writer(Participant& participant, const std::string& topic, const dds_topic_descriptor_t* descriptor,
                           QosProfile profile) {
  const dds_entity_t handle = participant.topic(topic, descriptor);
  dds_qos_t* qos = make_qos(profile, false);
  const dds_entity_t writer = dds_create_writer(participant.get(), handle, qos, nullptr);
  dds_delete_qos(qos);
  return writer;
}

dds_entity_t create_reader(Participant& participant, const std::string& topic, const dds_topic_descriptor_t* descriptor,
                           QosProfile profile) {
  const dds_entity_t handle = participant.topic(topic, descriptor);
  dds_qos_t* qos = make_qos(profile, true);
  const dds_entity_t reader = dds_create_reader(participant.get(), handle, qos, nullptr);
  dds_delete_qos(qos);
  return reader;
}

std::uint32_t publication_matched(dds_entity_t writer) noexcept {
  dds_publication_matched_status_t status{};
  if (dds_get_publication_matched_status(writer, &status) < 0) return 0;
  return status.current_count;
}

std::uint32_t subscription_matched(dds_entity_t reader) noexcept {
  dds_subscription_matched_status_t status{};
  if (dds_get_subscription_matched_status(reader, &status) < 0) return 0;
  return status.current_count;
}

}  // namespace detail

}  // namespace formation::dds
