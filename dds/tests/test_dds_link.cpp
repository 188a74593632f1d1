// The emulated link (link.hpp): its spec, its refusals, and its draws against closed forms — the
// Gilbert–Elliott chain's stationary loss and mean burst length, the delay's range — on seeded samples.

#include "formation/dds/link.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "formation/core/validation.hpp"

namespace formation::dds {
namespace {

constexpr int kSamples = 200000;
// Five standard deviations of a fraction estimated from kSamples independent draws at p = 0.5.
const double kFractionTolerance = 5.0 * std::sqrt(0.25 / kSamples);

std::string refusal(const std::string& spec) {
  try {
    static_cast<void>(parse_link(spec));
  } catch (const ParameterError& error) {
    return error.what();
  }
  return "accepted";
}

TEST(DdsLink, SpecRoundTripsAndOffIsNothing) {
  EXPECT_FALSE(parse_link("").enabled());
  EXPECT_FALSE(parse_link("off").enabled());
  EXPECT_FALSE(parse_link("seed=5").enabled());
  const LinkParams params = parse_link("loss=0.1,p_good_bad=0.05,p_bad_good=0.25,loss_bad=0.8,latency=0.1,jitter=0.02,seed=9");
  EXPECT_TRUE(params.enabled());
  EXPECT_EQ(params.loss, 0.1);
  EXPECT_EQ(params.p_good_bad, 0.05);
  EXPECT_EQ(params.p_bad_good, 0.25);
  EXPECT_EQ(params.loss_good, 0.0);
  EXPECT_EQ(params.loss_bad, 0.8);
  EXPECT_EQ(params.latency, 0.1);
  EXPECT_EQ(params.jitter, 0.02);
  EXPECT_EQ(params.seed, 9u);
  const LinkParams again = parse_link(to_string(params));
  EXPECT_EQ(to_string(again), to_string(params));
  EXPECT_TRUE(parse_link("latency=0.05").enabled());
  const LinkParams one_topic = parse_link("loss=1,topic=leader/leader_state");
  EXPECT_TRUE(one_topic.applies_to("rt/leader/leader_state"));
  EXPECT_FALSE(one_topic.applies_to("rt/left/leader_state"));
  EXPECT_FALSE(one_topic.applies_to("rt/left/odom"));
  EXPECT_EQ(to_string(parse_link(to_string(one_topic))), to_string(one_topic));
  EXPECT_TRUE(params.applies_to("rt/left/odom"));
}

TEST(DdsLink, RefusesUnknownKeysBadNumbersAndValuesPastTheirLimits) {
  EXPECT_NE(refusal("los=0.1").find("--link: unknown key \"los\""), std::string::npos) << refusal("los=0.1");
  // Each specification and its whole message.
  const std::pair<const char*, const char*> refused[] = {
      {"loss=abc", "--link loss: \"abc\" is not a number"},
      {"loss=", "--link loss: \"\" is not a number"},
      {"loss=1.5", "--link loss: 1.5 must be within [0, 1]"},
      {"loss=nan", "--link loss: nan is not a finite number"},
      {"p_bad_good=0", "--link p_bad_good: 0 must be greater than 0"},
      {"latency=-0.1", "--link latency: -0.1 must be within [0, 10]"},
      {"latency=8,jitter=3", "--link latency + jitter: 11 s must be at most 10 s"},
      {"topic=a;b", "--link topic: \"a;b\" is not a topic name (letters, digits, '_' and '/')"},
      {"seed=-1", "--link seed: \"-1\" is not a non-negative integer below 2^64"},
  };
  for (const auto& [spec, message] : refused) EXPECT_EQ(refusal(spec), message) << spec;
}

TEST(DdsLink, IndependentLossMatchesItsProbability) {
  for (const double loss : {0.1, 0.3, 0.5}) {
    LinkParams params;
    params.loss = loss;
    LinkEmulator link(params, "rt/left/cmd_vel");
    int lost = 0;
    for (int i = 0; i < kSamples; ++i) lost += link.deliver_at(i) ? 0 : 1;
    EXPECT_NEAR(static_cast<double>(lost) / kSamples, loss, kFractionTolerance) << loss;
    EXPECT_EQ(link.lost(), static_cast<std::uint64_t>(lost));
    EXPECT_EQ(link.samples(), static_cast<std::uint64_t>(kSamples));
    EXPECT_NEAR(params.mean_loss(), loss, 1e-15);
  }
}

TEST(DdsLink, GilbertElliottLossAndBurstsMatchTheChainsClosedForms) {
  LinkParams params;
  params.p_good_bad = 0.05;
  params.p_bad_good = 0.2;
  params.loss_good = 0.02;
  params.loss_bad = 0.9;
  // Stationary share of the bad state, π = p_gb/(p_gb + p_bg) = 0.2; loss (1 − π)·0.02 + π·0.9.
  const double expected = 0.8 * 0.02 + 0.2 * 0.9;
  EXPECT_NEAR(params.mean_loss(), expected, 1e-15);
  LinkEmulator link(params, "rt/leader/leader_state");
  int lost = 0;
  int bad_runs = 0;
  int bad_samples = 0;
  bool was_bad = false;
  for (int i = 0; i < kSamples; ++i) {
    const bool bad = link.bad();  // the state this sample is sent in
    lost += link.deliver_at(i) ? 0 : 1;
    bad_samples += bad ? 1 : 0;
    bad_runs += bad && !was_bad ? 1 : 0;
    was_bad = bad;
  }
  // The chain mixes over ~1/(p_gb + p_bg) = 4 samples: the estimates' spread is a few times that of
  // independent draws.
  EXPECT_NEAR(static_cast<double>(lost) / kSamples, expected, 4.0 * kFractionTolerance);
  EXPECT_NEAR(static_cast<double>(bad_samples) / kSamples, 0.2, 4.0 * kFractionTolerance);
  // A bad spell lasts 1/p_bg = 5 samples on average (geometric).
  EXPECT_NEAR(static_cast<double>(bad_samples) / bad_runs, 5.0, 0.2);
}

TEST(DdsLink, DelayIsTheLatencyWithinTheJitterAfterTheSourceTime) {
  LinkParams params;
  params.latency = 0.1;
  params.jitter = 0.02;
  LinkEmulator link(params, "rt/right/odom");
  double sum = 0.0;
  double low = 1.0;
  double high = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    const std::int64_t source = 1'000'000'000LL * i;
    const std::optional<std::int64_t> at = link.deliver_at(source);
    ASSERT_TRUE(at.has_value());
    const double delay = static_cast<double>(*at - source) * 1e-9;
    sum += delay;
    low = std::min(low, delay);
    high = std::max(high, delay);
  }
  EXPECT_GE(low, 0.08 - 1e-9);
  EXPECT_LE(high, 0.12 + 1e-9);
  EXPECT_LT(low, 0.0801);  // the whole range is used
  EXPECT_GT(high, 0.1199);
  EXPECT_NEAR(sum / kSamples, 0.1, 1e-4);
  // Never before the source time, whatever the jitter.
  params.latency = 0.01;
  params.jitter = 0.05;
  LinkEmulator wide(params, "rt/right/odom");
  for (int i = 0; i < 10000; ++i) EXPECT_GE(*wide.deliver_at(i), i);
}

TEST(DdsLink, TheSameSeedAndTopicDrawTheSameAndOthersDiffer) {
  const LinkParams params = parse_link("loss=0.3,latency=0.05,jitter=0.05,seed=4");
  const auto draws = [&](const LinkParams& p, const std::string& topic) {
    LinkEmulator link(p, topic);
    std::vector<std::int64_t> out;
    for (int i = 0; i < 1000; ++i) out.push_back(link.deliver_at(i).value_or(-1));
    return out;
  };
  EXPECT_EQ(draws(params, "rt/left/joint_states"), draws(params, "rt/left/joint_states"));
  EXPECT_NE(draws(params, "rt/left/joint_states"), draws(params, "rt/right/joint_states"));
  LinkParams other = params;
  other.seed = 5;
  EXPECT_NE(draws(params, "rt/left/joint_states"), draws(other, "rt/left/joint_states"));
}

}  // namespace
}  // namespace formation::dds
