#include "formation/dds/link.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "formation/core/validation.hpp"

namespace formation::dds {

namespace {

constexpr const char* kOption = "--link";

std::string shortest(double value) {
  char text[32];
  const auto result = std::to_chars(text, text + sizeof text, value);
  return std::string(text, result.ptr);
}

/// FNV-1a: a stream's own seed from its name, the same in every process and run.
std::uint64_t stream_hash(std::string_view stream) {
  std::uint64_t hash = 1469598103934665603ULL;
  for (const char c : stream) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ULL;
  }
  return hash;
}

}  // namespace

bool LinkParams::enabled() const noexcept {
  return loss > 0.0 || (p_good_bad > 0.0 && loss_bad > 0.0) || loss_good > 0.0 || latency > 0.0 || jitter > 0.0;
}

bool LinkParams::applies_to(std::string_view name) const noexcept {
  return topic.empty() || name.find(topic) != std::string_view::npos;
}

double LinkParams::mean_loss() const noexcept {
  const double bad = p_good_bad + p_bad_good > 0.0 ? p_good_bad / (p_good_bad + p_bad_good) : 0.0;
  const double burst = (1.0 - bad) * loss_good + bad * loss_bad;
  return 1.0 - (1.0 - loss) * (1.0 - burst);
}

void LinkParams::validate() const {
  const std::string prefix = std::string(kOption) + " ";
  require_in_range(prefix + "loss", loss, 0.0, 1.0);
  require_in_range(prefix + "p_good_bad", p_good_bad, 0.0, 1.0);
  require_in_range(prefix + "p_bad_good", p_bad_good, 0.0, 1.0);
  require_positive(prefix + "p_bad_good", p_bad_good);  // 0 would stay bad for ever
  require_in_range(prefix + "loss_good", loss_good, 0.0, 1.0);
  require_in_range(prefix + "loss_bad", loss_bad, 0.0, 1.0);
  require_in_range(prefix + "latency", latency, 0.0, kMaxLinkDelay);
  require_in_range(prefix + "jitter", jitter, 0.0, kMaxLinkDelay);
  if (latency + jitter > kMaxLinkDelay) {
    throw ParameterError(prefix + "latency + jitter",
                         shortest(latency + jitter) + " s must be at most " + shortest(kMaxLinkDelay) + " s");
  }
}

LinkParams parse_link(std::string_view spec) {
  LinkParams params;
  if (spec.empty() || spec == "off") return params;
  while (!spec.empty()) {
    const std::size_t end = std::min(spec.find(','), spec.size());
    const std::string_view pair = spec.substr(0, end);
    spec.remove_prefix(std::min(end + 1, spec.size()));
    const std::size_t equals = pair.find('=');
    const std::string key(pair.substr(0, equals));
    const std::string_view text = equals == std::string_view::npos ? std::string_view() : pair.substr(equals + 1);
    if (key == "topic") {
      const bool valid = !text.empty() && std::all_of(text.begin(), text.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '/';
      });
      if (!valid) {
        throw ParameterError(std::string(kOption) + " topic",
                             "\"" + std::string(text) + "\" is not a topic name (letters, digits, '_' and '/')");
      }
      params.topic = text;
      continue;
    }
    if (key == "seed") {
      std::uint64_t seed = 0;
      const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), seed);
      if (text.empty() || ec != std::errc() || ptr != text.data() + text.size()) {
        throw ParameterError(std::string(kOption) + " seed",
                             "\"" + std::string(text) + "\" is not a non-negative integer below 2^64");
      }
      params.seed = seed;
      continue;
    }
    double* field = key == "loss"         ? &params.loss
                    : key == "p_good_bad" ? &params.p_good_bad
                    : key == "p_bad_good" ? &params.p_bad_good
                    : key == "loss_good"  ? &params.loss_good
                    : key == "loss_bad"   ? &params.loss_bad
                    : key == "latency"    ? &params.latency
                    : key == "jitter"     ? &params.jitter
                                          : nullptr;
    if (field == nullptr) {
      throw ParameterError(kOption, "unknown key \"" + key +
                                        "\" (keys: loss, p_good_bad, p_bad_good, loss_good, loss_bad, latency, "
                                        "jitter, seed, topic; \"key=value,key=value\")");
    }
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || ec != std::errc() || ptr != text.data() + text.size()) {
      throw ParameterError(std::string(kOption) + " " + key, "\"" + std::string(text) + "\" is not a number");
    }
    *field = value;
  }
  params.validate();
  return params;
}

std::string to_string(const LinkParams& params) {
  return "loss=" + shortest(params.loss) + ",p_good_bad=" + shortest(params.p_good_bad) +
         ",p_bad_good=" + shortest(params.p_bad_good) + ",loss_good=" + shortest(params.loss_good) +
         ",loss_bad=" + shortest(params.loss_bad) + ",latency=" + shortest(params.latency) +
         ",jitter=" + shortest(params.jitter) + ",seed=" + std::to_string(params.seed) +
         (params.topic.empty() ? "" : ",topic=" + params.topic);
}

LinkEmulator::LinkEmulator(const LinkParams& params, std::string_view stream)
    : params_(params), random_(params.seed ^ stream_hash(stream)) {}

double LinkEmulator::uniform() { return static_cast<double>(random_() >> 11) * 0x1.0p-53; }

std::optional<std::int64_t> LinkEmulator::deliver_at(std::int64_t source_time) {
  ++samples_;
  // Every draw is made for every sample, so that one parameter does not shift the others' sequences.
  const double independent = uniform();
  const double burst = uniform();
  const double move = uniform();
  const double spread = uniform();
  const bool lost = independent < params_.loss || burst < (bad_ ? params_.loss_bad : params_.loss_good);
  bad_ = bad_ ? move >= params_.p_bad_good : move < params_.p_good_bad;
  if (lost) {
    ++lost_;
    return std::nullopt;
  }
  const double delay = std::max(0.0, params_.latency + params_.jitter * (2.0 * spread - 1.0));
  return source_time + static_cast<std::int64_t>(std::llround(delay * 1e9));
}

}  // namespace formation::dds
