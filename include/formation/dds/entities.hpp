#pragma once
// A thin C++ layer over the Cyclone DDS C API (dds/dds.h): owned entities, typed readers and writers
// of the idlc-generated C types, ROS 2's QoS profiles, and a wait set. Like rmw_cyclonedds, every
// reader and writer carries its type's hash in USER_DATA ("typehash=RIHS01_...;") and a participant
// can announce itself as a ROS 2 node on ros_discovery_info. Nothing here knows about the formation;
// the role loops in nodes.hpp use it.

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <queue>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "formation/core/enum_names.hpp"
#include "formation/dds/link.hpp"

#include "rmw_dds_common.h"  // generated from dds/idl/rmw_dds_common.idl

namespace formation::dds {

/// A DDS call failed: "what (topic): Cyclone's reason".
class DdsError : public std::runtime_error {
 public:
  DdsError(const std::string& what, dds_return_t code);
};

/// Owns one DDS entity; deleting it deletes its children (a participant its readers and writers).
class Entity {
 public:
  Entity() = default;
  /// Takes ownership of `handle`; a negative handle is an error code and throws DdsError(`what`).
  Entity(dds_entity_t handle, const std::string& what);
  ~Entity();
  Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  [[nodiscard]] dds_entity_t get() const noexcept { return handle_; }

 private:
  dds_entity_t handle_{0};
};

/// The QoS of ROS 2 (rmw_cyclonedds maps rmw's profiles to these), with XCDR1 as rmw_cyclonedds
/// puts on the wire.
enum class QosProfile {
  ros_default,         ///< rmw_qos_profile_default: reliable, volatile, keep last 10
  ros_clock,           ///< rclcpp::ClockQoS: best effort, volatile, keep last 1
  latest_state,        ///< the formation's readers of high-rate state: best effort, volatile, keep last 10
                       ///< (a lost sample is not repaired and holds back nothing; the newest one read wins)
  ros_discovery_info,  ///< rmw_dds_common's ros_discovery_info: reliable, transient local, writers keep
                       ///< last 1, readers keep all
};

/// A ROS 2 GID as Iron and later make it from a DDS entity: the 16 bytes of its DDS GUID.
using Gid = std::array<std::uint8_t, 16>;
[[nodiscard]] Gid gid_of(dds_entity_t entity);

/// The DDS topic on which ROS 2 processes announce their nodes (no rt/ prefix).
inline constexpr const char* kDiscoveryInfoTopic = "ros_discovery_info";
using ParticipantEntitiesInfoMsg = rmw_dds_common_msg_dds__ParticipantEntitiesInfo_;

/// The profile described as ROS 2 names it.
[[nodiscard]] std::string to_string(QosProfile profile);

/// FORMATION_DDS_SHARED_MEMORY=1 (docs/dds.md, "Shared memory on one host"): the processes exchange samples
/// through iceoryx, so readers take their own participant's samples too. Read once.
[[nodiscard]] bool shared_memory_requested();

inline constexpr EnumName<QosProfile> kQosProfileNames[]{
    {QosProfile::ros_default, "reliable, volatile, keep last 10 (ROS 2 default)"},
    {QosProfile::ros_clock, "best effort, volatile, keep last 1 (ROS 2 ClockQoS)"},
    {QosProfile::latest_state, "best effort, volatile, keep last 10 (latest state)"},
    {QosProfile::ros_discovery_info, "reliable, transient local, keep last 1 (ROS 2 ros_discovery_info)"}};

/// The USER_DATA key that names the run of a formation process's reader or writer, after its type hash:
/// "typehash=RIHS01_...;formation_run=<run>;". ROS 2 reads only its own keys there (rmw_dds_common's
/// parse_key_value), so topics, types and hashes stay what ROS 2 tools see.
inline constexpr std::string_view kRunUserDataKey = "formation_run";

/// The most characters of a run id; a run id is letters, digits, '_' and '-' (no ';' or '=', which
/// USER_DATA's key=value; pairs would split).
inline constexpr std::size_t kMaxRunIdLength = 64;

/// Throws std::invalid_argument naming `source` (the option) when `run` is not a valid run id.
void require_valid_run_id(std::string_view run, std::string_view source);

/// The value of `key` in USER_DATA of the form "key=value;key=value;...", or none when it is not there.
[[nodiscard]] std::optional<std::string> user_data_value(std::string_view user_data, std::string_view key);

/// A run's verdicts on the endpoints its participant has matched (true: of the run or of none), shared
/// with Cyclone's receive threads, which consult them before a sample enters a reader's history.
class RunVerdicts {
 public:
  explicit RunVerdicts(std::string run) : run_(std::move(run)) {}
  [[nodiscard]] const std::string& run() const noexcept { return run_; }
  [[nodiscard]] std::optional<bool> find(dds_instance_handle_t endpoint) const;
  void set(dds_instance_handle_t endpoint, bool same_run);

 private:
  std::string run_;
  mutable std::mutex mutex_;
  std::unordered_map<dds_instance_handle_t, bool> verdicts_;
};

/// What the topic filter of a run's topic reads (RunVerdicts) and counts (the samples it kept out).
struct RunTopicFilter {
  const RunVerdicts* verdicts{nullptr};
  std::atomic<std::uint64_t> other_run_samples{0};
};

/// The times at which a participant's emulated links (link.hpp) next pass a held sample on: its wait sets
/// wake then. Used from the participant's own thread only.
class LinkSchedule {
 public:
  void add(std::int64_t due) { due_.push(due); }
  /// s until the earliest time still to come (0 when one has come: it is forgotten, the caller takes it);
  /// none when nothing is held.
  [[nodiscard]] std::optional<double> wait_left(std::int64_t now);

 private:
  std::priority_queue<std::int64_t, std::vector<std::int64_t>, std::greater<>> due_;
};

/// One participant in a domain (USER_DATA "enclave=/;" as rmw_cyclonedds sets it), the topics its
/// readers and writers use (created once per name), and the GIDs of those readers and writers.
///
/// A participant of a run (`run` given) marks each of its readers and writers with the run, and its
/// readers hear only writers of the same run or of no run (ROS 2 nodes, tools): two runs on one domain
/// do not hear each other, whatever their topics. A participant of no run hears every writer. The
/// samples of another run's writer are kept out of the readers' histories (a topic filter), so that they
/// cannot push the run's own samples out of a keep-last history either.
class Participant {
 public:
  /// `link`, when it emulates anything, applies to every reader created on the participant.
  explicit Participant(std::uint32_t domain, std::optional<std::string> run = std::nullopt,
                       const LinkParams& link = {});

  [[nodiscard]] dds_entity_t get() const noexcept { return participant_.get(); }
  [[nodiscard]] std::uint32_t domain() const noexcept { return domain_; }
  /// The run's verdicts; null for a participant of no run.
  [[nodiscard]] const std::shared_ptr<RunVerdicts>& verdicts() const noexcept { return verdicts_; }
  /// The emulated link of its readers; none when off.
  [[nodiscard]] const std::optional<LinkParams>& link() const noexcept { return link_; }
  /// When its readers' held samples are due (null when the link is off).
  [[nodiscard]] const std::shared_ptr<LinkSchedule>& link_schedule() const noexcept { return link_schedule_; }
  /// The filter of the topic `name` (created by topic()); null for a participant of no run.
  [[nodiscard]] RunTopicFilter* topic_filter(const std::string& name) const;
  /// The topic `name` of type `descriptor`, created on first use.
  [[nodiscard]] dds_entity_t topic(const std::string& name, const dds_topic_descriptor_t* descriptor);

  /// Announces the participant on ros_discovery_info as rmw_dds_common does, as the host of the
  /// ROS 2 node /`name` with the GIDs of the readers and writers created on it since the previous
  /// announcement, so that `ros2 node list` and `ros2 node info` show it. A participant may host several
  /// nodes, each announced after its readers and writers are created (what a ROS 2 component container
  /// announces: one participant, a list of nodes); every announcement publishes them all. `name` must be
  /// a ROS 2 node name (letters, digits, '_', not starting with a digit, at most 256 characters), once
  /// per participant.
  void announce_node(const std::string& name);
  /// Readers created from now on also take the samples of this participant's own writers: the nodes
  /// one participant hosts read each other's topics. Off by default, as ROS 2 readers ignore their own
  /// participant's writers.
  void hear_itself() noexcept { hears_itself_ = true; }
  [[nodiscard]] bool hears_itself() const noexcept { return hears_itself_; }
  /// Records a reader or writer created on this participant (Reader and Writer do), for the next
  /// announce_node.
  void add_endpoint(dds_entity_t endpoint, bool is_reader);

 private:
  void publish_entities_info();

  std::uint32_t domain_;
  std::shared_ptr<RunVerdicts> verdicts_;
  std::optional<LinkParams> link_;
  std::shared_ptr<LinkSchedule> link_schedule_;
  std::map<std::string, std::unique_ptr<RunTopicFilter>> filters_;  ///< stable addresses, held by Cyclone
  Entity participant_;
  std::map<std::string, Entity> topics_;
  struct HostedNode {
    std::string name;
    std::vector<Gid> readers;
    std::vector<Gid> writers;
  };
  std::vector<HostedNode> nodes_;       ///< in the order announced
  std::vector<Gid> unclaimed_readers_;  ///< created since the last announce_node
  std::vector<Gid> unclaimed_writers_;
  bool hears_itself_{false};
  Entity discovery_writer_;
};

/// The idlc-generated descriptor of a C type; specialised for every message type in messages.hpp.
template <typename T>
struct Descriptor;
template <>
struct Descriptor<ParticipantEntitiesInfoMsg> {
  static const dds_topic_descriptor_t* get() noexcept { return &rmw_dds_common_msg_dds__ParticipantEntitiesInfo__desc; }
};

/// Which matched endpoints of a reader or writer belong to its participant's run (Participant): the
/// others' samples are not passed on and they are not counted as matched. Decided once per endpoint,
/// from its USER_DATA as discovery reported it, into the participant's RunVerdicts.
class RunFilter {
 public:
  RunFilter() = default;
  RunFilter(const Participant& participant, const std::string& topic)
      : verdicts_(participant.verdicts()), topic_(participant.topic_filter(topic)) {}

  /// Decides on the writers `reader` has matched since the last call, so that the topic filter keeps
  /// their samples out from then on.
  void update(dds_entity_t reader);
  /// True when a sample from the matched writer `writer` of `reader` is to be passed on; counts the others.
  bool accepts_sample(dds_entity_t reader, dds_instance_handle_t writer);
  /// The matched endpoints of `endpoint` (a reader's writers, a writer's readers) of this run or of none.
  [[nodiscard]] std::uint32_t matched(dds_entity_t endpoint, bool is_reader) const;
  /// Samples of writers of another run, kept out of the history or not passed on.
  [[nodiscard]] std::uint64_t other_run_samples() const noexcept {
    return topic_ != nullptr ? topic_->other_run_samples.load() : 0;
  }

 private:
  [[nodiscard]] bool same_run(dds_entity_t endpoint, bool is_reader, dds_instance_handle_t peer) const;

  std::shared_ptr<RunVerdicts> verdicts_;
  RunTopicFilter* topic_{nullptr};
  std::uint32_t matched_total_{0};  ///< the reader's total matches when update() last looked
};

/// A writer of T, on `topic` with `profile`.
template <typename T>
class Writer {
 public:
  Writer() = default;
  Writer(Participant& participant, const std::string& topic, QosProfile profile);

  /// Publishes one sample. False (and a counted error) when DDS refuses it; never throws.
  bool write(const T& sample) noexcept;
  /// Readers matched right now.
  [[nodiscard]] std::uint32_t matched() const noexcept;
  [[nodiscard]] const std::string& topic() const noexcept { return topic_; }
  [[nodiscard]] std::uint64_t errors() const noexcept { return errors_; }

 private:
  Entity writer_;
  std::string topic_;
  RunFilter filter_;
  std::uint64_t errors_{0};
};

/// A reader of T, on `topic` with `profile`, ignoring the participant's own writers (as ROS 2 does) and
/// the writers of another run (Participant).
template <typename T>
class Reader {
 public:
  Reader() = default;
  Reader(Participant& participant, const std::string& topic, QosProfile profile);

  /// Takes every sample available and calls `on_sample(const T&)` for each one that carries data from
  /// a writer of this run (or of none). Returns how many it passed on. On an emulated link (link.hpp),
  /// what it passes on are the samples whose delivery time has come; the lost ones never.
  template <typename F>
  std::size_t take_each(F&& on_sample);
  /// The reader's emulated link; none when off.
  [[nodiscard]] const std::optional<LinkEmulator>& link() const noexcept { return link_; }
  /// Writers of this run (or of none) matched right now.
  [[nodiscard]] std::uint32_t matched() const noexcept;
  /// Samples taken from writers of another run and not passed on.
  [[nodiscard]] std::uint64_t other_run_samples() const noexcept { return filter_.other_run_samples(); }
  /// A read condition that triggers while samples are available, for a WaitSet.
  [[nodiscard]] dds_entity_t condition() const noexcept { return condition_.get(); }
  /// Calls `callback(reader, arg)` on Cyclone's receive thread whenever samples arrive, so that a process
  /// can act on them without a hop to a thread blocked on a WaitSet. The read condition still triggers.
  void on_data_available(dds_on_data_available_fn callback, void* arg);
  [[nodiscard]] dds_entity_t get() const noexcept { return reader_.get(); }
  [[nodiscard]] const std::string& topic() const noexcept { return topic_; }

 private:
  struct Unref {
    void operator()(ddsi_serdata* data) const noexcept { ddsi_serdata_unref(data); }
  };
  using Held = std::unique_ptr<ddsi_serdata, Unref>;
  template <typename F>
  std::size_t take_through_link(F&& on_sample);

  Entity reader_;
  Entity condition_;
  std::string topic_;
  RunFilter filter_;
  std::optional<LinkEmulator> link_;
  std::shared_ptr<LinkSchedule> schedule_;
  std::multimap<std::int64_t, Held> held_;  ///< by delivery time (ns, the writers' clock)
};

/// A condition the process triggers itself, for a WaitSet: how one thread ends another's wait when only
/// some arrivals need that thread (a listener that handled the others itself).
class GuardCondition {
 public:
  explicit GuardCondition(Participant& participant);
  /// Wakes a wait on a WaitSet this condition is attached to, now or at its next wait. Never throws.
  void trigger() noexcept;
  /// Lets the next wait block again.
  void reset() noexcept;
  [[nodiscard]] dds_entity_t get() const noexcept { return guard_.get(); }

 private:
  Entity guard_;
};

/// Blocks until one of the attached conditions triggers or a timeout passes.
class WaitSet {
 public:
  explicit WaitSet(Participant& participant);
  void attach(dds_entity_t condition);
  /// Waits up to `seconds` (≥ 0), and no longer than until the participant's emulated links have a
  /// held sample due. True when a condition triggered.
  bool wait(double seconds);

 private:
  Entity waitset_;
  std::shared_ptr<LinkSchedule> schedule_;
};

// --- template definitions ---

namespace detail {
[[nodiscard]] dds_entity_t create_writer(Participant& participant, const std::string& topic,
                                         const dds_topic_descriptor_t* descriptor, QosProfile profile);
[[nodiscard]] dds_entity_t create_reader(Participant& participant, const std::string& topic,
                                         const dds_topic_descriptor_t* descriptor, QosProfile profile);
}  // namespace detail

template <typename T>
Writer<T>::Writer(Participant& participant, const std::string& topic, QosProfile profile)
    : writer_(detail::create_writer(participant, topic, Descriptor<T>::get(), profile),
              "dds_create_writer(" + topic + ")"),
      topic_(topic),
      filter_(participant, topic) {}

template <typename T>
bool Writer<T>::write(const T& sample) noexcept {
  if (dds_write(writer_.get(), &sample) < 0) {
    ++errors_;
    return false;
  }
  return true;
}

template <typename T>
std::uint32_t Writer<T>::matched() const noexcept {
  return filter_.matched(writer_.get(), false);
}

template <typename T>
Reader<T>::Reader(Participant& participant, const std::string& topic, QosProfile profile)
    : reader_(detail::create_reader(participant, topic, Descriptor<T>::get(), profile),
              "dds_create_reader(" + topic + ")"),
      condition_(dds_create_readcondition(reader_.get(), DDS_ANY_STATE), "dds_create_readcondition(" + topic + ")"),
      topic_(topic),
      filter_(participant, topic),
      schedule_(participant.link_schedule()) {
  if (participant.link() && participant.link()->applies_to(topic)) link_.emplace(*participant.link(), topic);
}

template <typename T>
template <typename F>
std::size_t Reader<T>::take_each(F&& on_sample) {
  if (link_) return take_through_link(on_sample);
  constexpr std::size_t kBatch = 16;
  std::size_t passed = 0;
  filter_.update(reader_.get());
  for (;;) {
    void* samples[kBatch] = {nullptr};  // a null first pointer asks Cyclone for a loan
    dds_sample_info_t infos[kBatch];
    const dds_return_t taken = dds_take(reader_.get(), samples, infos, kBatch, kBatch);
    if (taken <= 0) break;
    for (dds_return_t i = 0; i < taken; ++i) {
      if (!infos[i].valid_data || !filter_.accepts_sample(reader_.get(), infos[i].publication_handle)) continue;
      on_sample(*static_cast<const T*>(samples[i]));
      ++passed;
    }
    static_cast<void>(dds_return_loan(reader_.get(), samples, taken));
    if (static_cast<std::size_t>(taken) < kBatch) break;
  }
  return passed;
}

template <typename T>
template <typename F>
std::size_t Reader<T>::take_through_link(F&& on_sample) {
  // The serialized samples are held (reference counted, no copy) and deserialized when delivered.
  constexpr std::size_t kBatch = 16;
  filter_.update(reader_.get());
  for (;;) {
    ddsi_serdata* data[kBatch] = {nullptr};
    dds_sample_info_t infos[kBatch];
    const dds_return_t taken = dds_takecdr(reader_.get(), data, kBatch, infos, DDS_ANY_STATE);
    if (taken <= 0) break;
    for (dds_return_t i = 0; i < taken; ++i) {
      Held held(data[i]);
      if (!infos[i].valid_data || !filter_.accepts_sample(reader_.get(), infos[i].publication_handle)) continue;
      if (const std::optional<std::int64_t> at = link_->deliver_at(infos[i].source_timestamp)) {
        schedule_->add(*at);
        held_.emplace(*at, std::move(held));
      }
    }
    if (static_cast<std::size_t>(taken) < kBatch) break;
  }
  struct Sample {
    T value{};
    ~Sample() { dds_sample_free(&value, Descriptor<T>::get(), DDS_FREE_CONTENTS); }
  };
  const dds_time_t now = dds_time();
  std::size_t passed = 0;
  while (!held_.empty() && held_.begin()->first <= now) {
    const Held held = std::move(held_.extract(held_.begin()).mapped());
    Sample sample;
    if (!ddsi_serdata_to_sample(held.get(), &sample.value, nullptr, nullptr)) continue;
    on_sample(static_cast<const T&>(sample.value));
    ++passed;
  }
  return passed;
}

template <typename T>
std::uint32_t Reader<T>::matched() const noexcept {
  return filter_.matched(reader_.get(), true);
}

template <typename T>
void Reader<T>::on_data_available(dds_on_data_available_fn callback, void* arg) {
  dds_listener_t* listener = dds_create_listener(arg);
  dds_lset_data_available(listener, callback);
  const dds_return_t result = dds_set_listener(reader_.get(), listener);
  dds_delete_listener(listener);
  if (result < 0) throw DdsError("dds_set_listener(" + topic_ + ")", result);
}

}  // namespace formation::dds
