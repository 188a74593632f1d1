#pragma once
// Emulated loss and latency on the formation's links (`--link`), for tests and measurements: the kernel
// of the development machine has no netem. It is applied on the receiving side of every reader of a
// formation process, after DDS has delivered a sample and before the process sees it: a sample is lost
// (independently with probability `loss`, and in bursts by a Gilbert–Elliott chain), or held until its
// source time (the writer's timestamp) plus the latency and a jitter. Off by default; nothing on the wire
// changes. It is emulation, not a model of a particular radio.

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <string_view>

namespace formation::dds {

/// The most delay (latency + jitter) a link may add, s: what a reader holds stays bounded (at 100 Hz,
/// 1000 samples per topic).
inline constexpr double kMaxLinkDelay = 10.0;

/// A link's emulated loss and delay. Loss: a sample is lost when an independent draw (`loss`) or the
/// Gilbert–Elliott chain's draw in its current state (`loss_good`, `loss_bad`) says so; the chain moves
/// from good to bad with probability `p_good_bad` and back with `p_bad_good`, once per sample (E. N.
/// Gilbert, "Capacity of a burst-noise channel", Bell Syst. Tech. J. 39, 1960; E. O. Elliott, 1963).
struct LinkParams {
  double loss{0.0};        ///< probability that a sample is lost, independently of the others, in [0, 1]
  double p_good_bad{0.0};  ///< per sample: good → bad, in [0, 1]
  double p_bad_good{1.0};  ///< per sample: bad → good, in (0, 1] (0 would stay bad for ever)
  double loss_good{0.0};   ///< loss probability in the good state, in [0, 1]
  double loss_bad{0.0};    ///< loss probability in the bad state, in [0, 1]
  double latency{0.0};     ///< s added to each sample's source time, ≥ 0
  double jitter{0.0};      ///< s: the delay is uniform in [latency − jitter, latency + jitter], at least 0
  std::uint64_t seed{1};   ///< the draws of each reader: its own stream from the seed and its topic
  std::string topic;       ///< only the readers whose DDS topic contains this (e.g. "leader_state"); empty: all

  /// Anything to emulate (any loss or delay).
  [[nodiscard]] bool enabled() const noexcept;
  /// The link applies to the reader of DDS topic `name`.
  [[nodiscard]] bool applies_to(std::string_view name) const noexcept;
  /// The long-run fraction of samples lost: with the chain's stationary share of bad, π = p_gb / (p_gb +
  /// p_bg), 1 − (1 − loss)·(1 − ((1 − π)·loss_good + π·loss_bad)).
  [[nodiscard]] double mean_loss() const noexcept;
  /// Throws ParameterError naming the field, its value and its limit.
  void validate() const;
};

/// `key=value` pairs separated by commas, e.g. "loss=0.1,latency=0.05,jitter=0.01,seed=7", or the bursty
/// "p_good_bad=0.05,p_bad_good=0.3,loss_bad=0.8,topic=leader_state"; "off" or "" is no emulation. A topic
/// is letters, digits, '_' and '/'. Throws ParameterError
/// ("--link") naming an unknown key or a value that is not a number, and validate()'s errors.
[[nodiscard]] LinkParams parse_link(std::string_view spec);
/// The spec that parse_link reads back to `params` (every field, shortest round-trip numbers).
[[nodiscard]] std::string to_string(const LinkParams& params);

/// One reader's emulated link: per sample, lost or the time at which it is delivered.
class LinkEmulator {
 public:
  /// `stream` tells the readers of one process apart (their topic), so that each draws its own sequence.
  LinkEmulator(const LinkParams& params, std::string_view stream);

  /// When a sample written at `source_time` (ns, the writer's clock) is to be passed on (ns, same clock),
  /// or none when it is lost. Advances the chain and the draws: one call per sample, in arrival order.
  [[nodiscard]] std::optional<std::int64_t> deliver_at(std::int64_t source_time);
  [[nodiscard]] bool bad() const noexcept { return bad_; }
  [[nodiscard]] std::uint64_t samples() const noexcept { return samples_; }
  [[nodiscard]] std::uint64_t lost() const noexcept { return lost_; }

 private:
  [[nodiscard]] double uniform();

  LinkParams params_;
  std::mt19937_64 random_;
  bool bad_{false};
  std::uint64_t samples_{0};
  std::uint64_t lost_{0};
};

}  // namespace formation::dds
