// The leader's velocity profile (paper eq 3–10 with docs/design.md, defect 4), checked by integrating V(t) back
// to S_max with a fine trapezoid rule, by finite differences of the sampled speed, by the closed-form
// phase times and by the inverse map T(S(t)) = t.

#include "formation/planning/velocity_profile.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "formation/core/validation.hpp"
#include "support/seeded_trials.hpp"

namespace formation {
namespace {

constexpr std::uint64_t kSeed = 777;
constexpr int kRandomProfiles = 60;
constexpr int kIntegrationSteps = 20000;
constexpr double kIntegralTolerance = 1e-9;  // relative, plus the bound of the steps across the kinks of V(t)
constexpr double kLimitTolerance = 1e-9;     // speeds and accelerations over their limits, relative
constexpr double kInverseTolerance = 1e-9;   // T(S(t)) − t in s, S(T(s)) − s in m, relative to the scale
constexpr double kPhaseTolerance = 1e-12;    // closed-form phase times, relative

struct Limits {
  double length;
  double max_speed;
  double max_accel;
};

Limits random_limits(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> log_length(std::log(0.5), std::log(2000.0));
  std::uniform_real_distribution<double> speed(0.1, 5.0);
  std::uniform_real_distribution<double> accel(0.05, 3.0);
  return {std::exp(log_length(rng)), speed(rng), accel(rng)};
}

// ∫₀^T V(t) dt by the trapezoid rule on the profile's own samples, and the checks along the way.
struct Sweep {
  double integral{0.0};
  double max_speed{0.0};
  double max_abs_accel_fd{0.0};  // |Δv/Δt| between neighbouring samples
  double max_reported_accel{0.0};
  double max_s_error{0.0};  // |S(t) − ∫₀^t V| over the samples
  bool s_monotone{true};
};

Sweep sweep(const MotionProfile& profile, int steps) {
  Sweep out;
  const double h = profile.duration() / steps;
  ProfileSample previous = profile.at(0.0);
  out.max_speed = previous.v;
  for (int k = 1; k <= steps; ++k) {
    const ProfileSample sample = profile.at(k == steps ? profile.duration() : k * h);
    out.integral += 0.5 * h * (previous.v + sample.v);
    out.max_speed = std::max(out.max_speed, sample.v);
    out.max_abs_accel_fd = std::max(out.max_abs_accel_fd, std::abs(sample.v - previous.v) / h);
    out.max_reported_accel = std::max(out.max_reported_accel, std::abs(sample.a));
    out.max_s_error = std::max(out.max_s_error, std::abs(sample.s - out.integral));
    out.s_monotone = out.s_monotone && sample.s >= previous.s;
    previous = sample;
  }
  return out;
}

TEST(TrapezoidalProfile, IntegratesBackToTheLengthWithinItsLimits) {
  std::mt19937_64 rng(kSeed);
  int triangular = 0;
  int trapezoidal = 0;
  for (int trial = 0; trial < kRandomProfiles; ++trial) {
    const Limits l = random_limits(rng);
    const MotionProfile profile = MotionProfile::trapezoidal(l.length, l.max_speed, l.max_accel);
    (profile.kind() == ProfileKind::triangular ? triangular : trapezoidal) += 1;
    const Sweep s = sweep(profile, kIntegrationSteps);
    // The trapezoid rule is exact on each linear piece of V(t); a step across one of the two kinks
    // misses at most a_max·h²/8.
    const double h = profile.duration() / kIntegrationSteps;
    const double kink_error = 2.0 * l.max_accel * h * h / 8.0;
    EXPECT_NEAR(s.integral, l.length, kIntegralTolerance * l.length + kink_error) << "trial " << trial;
    EXPECT_LE(s.max_s_error, kIntegralTolerance * l.length + kink_error) << "trial " << trial;
    EXPECT_TRUE(s.s_monotone);
    EXPECT_LE(s.max_speed, l.max_speed * (1.0 + kLimitTolerance)) << "trial " << trial;
    EXPECT_LE(s.max_abs_accel_fd, l.max_accel * (1.0 + kLimitTolerance)) << "trial " << trial;
    EXPECT_LE(s.max_reported_accel, l.max_accel * (1.0 + kLimitTolerance)) << "trial " << trial;
    // From rest to rest, ending on the length.
    EXPECT_EQ(profile.at(0.0).s, 0.0);
    EXPECT_EQ(profile.at(0.0).v, 0.0);
    EXPECT_NEAR(profile.at(profile.duration()).v, 0.0, kLimitTolerance * l.max_speed);
    EXPECT_NEAR(profile.at(profile.duration()).s, l.length, kInverseTolerance * l.length);
    EXPECT_NEAR(profile.at(profile.duration() + 5.0).s, l.length, kInverseTolerance * l.length);  // clamped
    EXPECT_EQ(profile.at(-1.0).s, 0.0);
    EXPECT_EQ(profile.length(), l.length);
  }
  // The random draw covers both shapes.
  EXPECT_GT(triangular, 5);
  EXPECT_GT(trapezoidal, 5);
}

TEST(TrapezoidalProfile, TimeOfDistanceInvertsDistanceOfTime) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  test_support::for_seeded_trials(kSeed + 1, kRandomProfiles, [&](std::mt19937_64& rng, int trial) {
    const Limits l = random_limits(rng);
    const MotionProfile profile = MotionProfile::trapezoidal(l.length, l.max_speed, l.max_accel);
    for (int i = 0; i < 50; ++i) {
      const double t = unit(rng) * profile.duration();
      // Where the speed goes to zero, T(S) is ill-conditioned: an error of a few ulp of S_max in s moves
      // T by √(2·δs/a_max). That is the floor of any implementation, not a defect.
      const double floor = std::sqrt(2.0 * 8.0 * std::numeric_limits<double>::epsilon() * l.length / l.max_accel);
      EXPECT_NEAR(profile.time_at(profile.at(t).s), t, kInverseTolerance * profile.duration() + floor)
          << "trial " << trial << " t " << t;
      const double s = unit(rng) * l.length;
      EXPECT_NEAR(profile.at(profile.time_at(s)).s, s, kInverseTolerance * l.length) << "trial " << trial << " s " << s;
    }
    EXPECT_EQ(profile.time_at(0.0), 0.0);
    EXPECT_NEAR(profile.time_at(l.length), profile.duration(), kPhaseTolerance * profile.duration());
  });
}

TEST(TrapezoidalProfile, PhaseTimesFollowCorrectedEq6) {
  std::mt19937_64 rng(kSeed + 2);
  int checked = 0;
  for (int trial = 0; trial < 4 * kRandomProfiles && checked < kRandomProfiles; ++trial) {
    const Limits l = random_limits(rng);
    const double accel_distance = 0.5 * l.max_speed * l.max_speed / l.max_accel;  // A of eq (5)
    if (l.length < 2.0 * accel_distance) continue;
    ++checked;
    const MotionProfile profile = MotionProfile::trapezoidal(l.length, l.max_speed, l.max_accel);
    const double t1 = l.max_speed / l.max_accel;                             // eq (3)
    const double t2 = t1 + (l.length - 2.0 * accel_distance) / l.max_speed;  // docs/design.md, defect 4
    ASSERT_EQ(profile.kind(), ProfileKind::trapezoidal);
    EXPECT_NEAR(profile.accel_time(), t1, kPhaseTolerance * t2);
    EXPECT_NEAR(profile.cruise_end(), t2, kPhaseTolerance * t2);
    EXPECT_NEAR(profile.duration(), t2 + t1, kPhaseTolerance * t2);  // eq (7)
    EXPECT_EQ(profile.peak_speed(), l.max_speed);
    // V(t) of eq (10): a·t, then V_max, then down at a_max to zero at t_max.
    for (const double f : {0.25, 0.5, 0.75}) {
      EXPECT_NEAR(profile.at(f * t1).v, l.max_accel * f * t1, kLimitTolerance * l.max_speed);
      EXPECT_NEAR(profile.at(t1 + f * (t2 - t1)).v, l.max_speed, kLimitTolerance * l.max_speed);
      EXPECT_NEAR(profile.at(t2 + f * t1).v, l.max_speed - l.max_accel * f * t1, kLimitTolerance * l.max_speed);
      EXPECT_NEAR(profile.at(t2 + f * t1).a, -l.max_accel, kLimitTolerance * l.max_accel);
    }
    // S at the end of each phase: A, then S2 = S_max − A (eq 8).
    EXPECT_NEAR(profile.at(t1).s, accel_distance, kInverseTolerance * l.length);
    EXPECT_NEAR(profile.at(t2).s, l.length - accel_distance, kInverseTolerance * l.length);
  }
  EXPECT_EQ(checked, kRandomProfiles);
}

TEST(TrapezoidalProfile, ShortPathIsTriangularWithPeakSqrtSa) {
  std::mt19937_64 rng(kSeed + 3);
  std::uniform_real_distribution<double> fraction(0.01, 0.999);
  for (int trial = 0; trial < kRandomProfiles; ++trial) {
    Limits l = random_limits(rng);
    l.length = fraction(rng) * l.max_speed * l.max_speed / l.max_accel;  // S_max < V_max²/a_max
    const MotionProfile profile = MotionProfile::trapezoidal(l.length, l.max_speed, l.max_accel);
    const double peak = std::sqrt(l.length * l.max_accel);
    ASSERT_EQ(profile.kind(), ProfileKind::triangular) << "trial " << trial;
    EXPECT_NEAR(profile.peak_speed(), peak, kPhaseTolerance * peak);
    EXPECT_LT(profile.peak_speed(), l.max_speed);
    EXPECT_NEAR(profile.accel_time(), peak / l.max_accel, kPhaseTolerance * profile.duration());
    EXPECT_NEAR(profile.cruise_end(), profile.accel_time(), kPhaseTolerance * profile.duration());  // no cruise
    EXPECT_NEAR(profile.duration(), 2.0 * std::sqrt(l.length / l.max_accel), kPhaseTolerance * profile.duration());
    const Sweep s = sweep(profile, kIntegrationSteps);
    EXPECT_NEAR(s.max_speed, peak, 1e-3 * peak);  // the sampled maximum is within a step of the peak
    EXPECT_LE(s.max_speed, peak * (1.0 + kLimitTolerance));
    const double h = profile.duration() / kIntegrationSteps;
    EXPECT_NEAR(s.integral, l.length, kIntegralTolerance * l.length + 2.0 * l.max_accel * h * h / 8.0);
    EXPECT_NEAR(profile.at(0.5 * profile.duration()).s, 0.5 * l.length, kInverseTolerance * l.length);
  }
}

TEST(TrapezoidalProfile, LengthOfExactlyTwoAHasNoCruise) {
  // S_max = V_max²/a_max: the two shapes meet; either way the peak is V_max and t2 = t1.
  const MotionProfile profile = MotionProfile::trapezoidal(4.0, 1.0, 0.25);
  EXPECT_NEAR(profile.peak_speed(), 1.0, 1e-15);
  EXPECT_NEAR(profile.accel_time(), 4.0, 1e-12);
  EXPECT_NEAR(profile.cruise_end(), 4.0, 1e-12);
  EXPECT_NEAR(profile.duration(), 8.0, 1e-12);
}

std::string error_field(double length, double speed, double accel) {
  try {
    static_cast<void>(MotionProfile::trapezoidal(length, speed, accel));
  } catch (const ParameterError& error) {
    return error.field();
  }
  return "accepted";
}

TEST(TrapezoidalProfile, RefusesNonPositiveOrNonFiniteInputs) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(error_field(0.0, 1.0, 1.0), "path length");
  EXPECT_EQ(error_field(-1.0, 1.0, 1.0), "path length");
  EXPECT_EQ(error_field(nan, 1.0, 1.0), "path length");
  EXPECT_EQ(error_field(10.0, 0.0, 1.0), "MotionProfile max_speed");
  EXPECT_EQ(error_field(10.0, -2.0, 1.0), "MotionProfile max_speed");
  EXPECT_EQ(error_field(10.0, inf, 1.0), "MotionProfile max_speed");
  EXPECT_EQ(error_field(10.0, 1.0, 0.0), "MotionProfile max_accel");
  EXPECT_EQ(error_field(10.0, 1.0, nan), "MotionProfile max_accel");
}

// A random speed limit over a random, non-uniform grid of s.
struct LimitTable {
  std::vector<double> s;
  std::vector<double> v;
  double max_accel;
};

LimitTable random_limit_table(std::mt19937_64& rng) {
  std::uniform_int_distribution<int> knots(3, 150);
  std::uniform_real_distribution<double> step(0.05, 3.0);
  std::uniform_real_distribution<double> speed(0.2, 3.0);
  std::uniform_real_distribution<double> accel(0.05, 2.0);
  LimitTable table;
  const int n = knots(rng);
  table.s.push_back(0.0);
  for (int i = 1; i < n; ++i) table.s.push_back(table.s.back() + step(rng));
  for (int i = 0; i < n; ++i) table.v.push_back(speed(rng));
  table.max_accel = accel(rng);
  return table;
}

TEST(TimeScaledProfile, RespectsSpeedLimitAndAcceleration) {
  std::mt19937_64 rng(kSeed + 4);
  for (int trial = 0; trial < kRandomProfiles; ++trial) {
    const LimitTable table = random_limit_table(rng);
    const MotionProfile profile = MotionProfile::time_scaled(table.s, table.v, table.max_accel);
    ASSERT_EQ(profile.kind(), ProfileKind::time_scaled);
    const double length = table.s.back();
    EXPECT_EQ(profile.length(), length);
    ASSERT_GT(profile.duration(), 0.0);
    EXPECT_EQ(profile.at(0.0).v, 0.0);
    EXPECT_NEAR(profile.at(profile.duration()).v, 0.0, 1e-12);
    EXPECT_NEAR(profile.at(profile.duration()).s, length, kInverseTolerance * length);

    // At every knot the speed is within the limit; between knots within the larger of the two limits
    // around it (the speed is monotone within a cell); |Δv/Δt| ≤ a_max throughout.
    const Sweep s = sweep(profile, kIntegrationSteps);
    // V(t) is linear between knots: a step across a knot misses at most 2·a_max·h²/8.
    const double h = profile.duration() / kIntegrationSteps;
    const double kink_error = static_cast<double>(table.s.size()) * 2.0 * table.max_accel * h * h / 8.0;
    EXPECT_NEAR(s.integral, length, kIntegralTolerance * length + kink_error) << "trial " << trial;
    EXPECT_LE(s.max_abs_accel_fd, table.max_accel * (1.0 + kLimitTolerance)) << "trial " << trial;
    EXPECT_LE(s.max_reported_accel, table.max_accel * (1.0 + kLimitTolerance)) << "trial " << trial;
    EXPECT_TRUE(s.s_monotone);
    for (std::size_t i = 0; i < table.s.size(); ++i) {
      const double t = profile.time_at(table.s[i]);
      EXPECT_LE(profile.at(t).v, table.v[i] * (1.0 + kLimitTolerance) + 1e-12) << "trial " << trial << " knot " << i;
    }
    for (int k = 0; k <= kIntegrationSteps; k += 7) {
      const ProfileSample sample = profile.at(k * h);
      const auto upper = std::upper_bound(table.s.begin(), table.s.end(), sample.s);
      const std::size_t i =
          std::min<std::size_t>(static_cast<std::size_t>(upper - table.s.begin()), table.s.size() - 1);
      const double limit = std::max(table.v[i], table.v[i == 0 ? 0 : i - 1]);
      EXPECT_LE(sample.v, limit * (1.0 + kLimitTolerance)) << "trial " << trial << " t " << k * h;
    }
  }
}

TEST(TimeScaledProfile, RespectsPerCellAccelerationLimitsAndIsTheFastest) {
  // In cell i the acceleration is (v_(i+1)² − v_i²)/(2Δs), the knot speeds read back through time_at.
  // Fastest: at every interior knot the speed is at its limit, or the cell before it accelerates at its
  // limit, or the cell after it decelerates at its limit (otherwise the knot could go faster).
  std::mt19937_64 rng(kSeed + 8);
  std::uniform_real_distribution<double> fraction(0.05, 1.5);
  int binding_speed = 0;
  int binding_accel = 0;
  for (int trial = 0; trial < kRandomProfiles; ++trial) {
    const LimitTable table = random_limit_table(rng);
    const std::size_t n = table.s.size();
    std::vector<double> cell_limit(n - 1);
    for (double& a : cell_limit) a = fraction(rng) * table.max_accel;
    const MotionProfile profile = MotionProfile::time_scaled(table.s, table.v, table.max_accel, cell_limit);
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = profile.at(profile.time_at(table.s[i])).v;
    // At the end v = √(2·a·(t_max − t)): a rounding of t in the round trip shows as ~1e-8 m/s.
    EXPECT_NEAR(v.front(), 0.0, 1e-12);
    EXPECT_NEAR(v.back(), 0.0, 1e-6);
    const auto cell_accel = [&](std::size_t i) {
      return (v[i + 1] * v[i + 1] - v[i] * v[i]) / (2.0 * (table.s[i + 1] - table.s[i]));
    };
    for (std::size_t i = 0; i + 1 < n; ++i) {
      const double allowed = std::min(table.max_accel, cell_limit[i]);
      EXPECT_LE(std::abs(cell_accel(i)), allowed * (1.0 + 1e-6) + 1e-9) << "trial " << trial << " cell " << i;
    }
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const bool at_speed = v[i] >= table.v[i] * (1.0 - 1e-9);
      const bool accelerating = cell_accel(i - 1) >= std::min(table.max_accel, cell_limit[i - 1]) * (1.0 - 1e-6);
      const bool decelerating = -cell_accel(i) >= std::min(table.max_accel, cell_limit[i]) * (1.0 - 1e-6);
      EXPECT_TRUE(at_speed || accelerating || decelerating) << "trial " << trial << " knot " << i << " v " << v[i];
      binding_speed += at_speed;
      binding_accel += !at_speed;
    }
  }
  // Both kinds of bound occur, so the certificate is exercised on each.
  EXPECT_GT(binding_speed, 0);
  EXPECT_GT(binding_accel, 0);
}

TEST(TimeScaledProfile, RefusesBadCellAccelerationLimits) {
  const std::vector<double> s{0.0, 1.0, 2.0};
  const std::vector<double> v{1.0, 1.0, 1.0};
  try {
    static_cast<void>(MotionProfile::time_scaled(s, v, 1.0, {1.0}));
    ADD_FAILURE() << "one limit for two cells was accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("one acceleration limit per cell (2), got 1"), std::string::npos)
        << error.what();
  }
  try {
    static_cast<void>(MotionProfile::time_scaled(s, v, 1.0, {1.0, 0.0}));
    ADD_FAILURE() << "a zero acceleration limit was accepted";
  } catch (const ParameterError& error) {
    EXPECT_NE(std::string(error.what()).find("acceleration limit between s=1 and s=2"), std::string::npos)
        << error.what();
  }
}

TEST(TimeScaledProfile, TimeOfDistanceInvertsDistanceOfTime) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  test_support::for_seeded_trials(kSeed + 5, kRandomProfiles, [&](std::mt19937_64& rng, int trial) {
    const LimitTable table = random_limit_table(rng);
    const MotionProfile profile = MotionProfile::time_scaled(table.s, table.v, table.max_accel);
    const double length = table.s.back();
    for (int i = 0; i < 50; ++i) {
      const double s = unit(rng) * length;
      EXPECT_NEAR(profile.at(profile.time_at(s)).s, s, kInverseTolerance * length) << "trial " << trial << " s " << s;
      const double t = unit(rng) * profile.duration();
      EXPECT_NEAR(profile.time_at(profile.at(t).s), t, 1e-6 * profile.duration()) << "trial " << trial << " t " << t;
    }
  });
}

TEST(TimeScaledProfile, ConstantLimitApproachesTheTrapezoid) {
  // Under a constant limit V on a fine grid, the fastest profile is the trapezoid of eq (3)–(10);
  // the knots lose at most one cell's worth of time at each of the two phase changes.
  const double length = 60.0;
  const double speed = 1.0;
  const double accel = 0.25;
  const double cell = 0.01;
  std::vector<double> s;
  for (int i = 0; i * cell <= length + 1e-12; ++i) s.push_back(i * cell);
  s.back() = length;
  const std::vector<double> limit(s.size(), speed);
  const MotionProfile scaled = MotionProfile::time_scaled(s, limit, accel);
  const double t1 = speed / accel;
  const double closed_form = 2.0 * t1 + (length - speed * t1) / speed;  // t_max of eq (7)
  EXPECT_GE(scaled.duration(), closed_form - 1e-9);
  EXPECT_LE(scaled.duration(), closed_form + 4.0 * cell / speed);
  EXPECT_NEAR(scaled.peak_speed(), speed, 1e-12);
  EXPECT_NEAR(scaled.accel_time(), t1, 2.0 * cell / speed);
}

TEST(TimeScaledProfile, RefusesBadTables) {
  EXPECT_THROW(static_cast<void>(MotionProfile::time_scaled({0.0}, {1.0}, 1.0)), std::invalid_argument);
  EXPECT_THROW(static_cast<void>(MotionProfile::time_scaled({0.0, 1.0, 2.0}, {1.0, 1.0}, 1.0)), std::invalid_argument);
  EXPECT_THROW(static_cast<void>(MotionProfile::time_scaled({0.0, 2.0, 1.0}, {1.0, 1.0, 1.0}, 1.0)),
               std::invalid_argument);
  EXPECT_THROW(static_cast<void>(MotionProfile::time_scaled({0.0, 1.0, 2.0}, {1.0, 0.0, 1.0}, 1.0)), ParameterError);
  EXPECT_THROW(static_cast<void>(MotionProfile::time_scaled({0.0, 1.0, 2.0}, {1.0, 1.0, 1.0}, 0.0)), ParameterError);
}

TEST(TimeScaledProfile, RefusesTablesThatCannotMove) {
  // A single cell cannot go from rest to rest at constant acceleration (both knot speeds are 0), and
  // a table that does not start at s = 0 does not describe the path from its start.
  EXPECT_THROW(static_cast<void>(MotionProfile::time_scaled({0.0, 10.0}, {1.0, 1.0}, 0.5)), std::invalid_argument);
  EXPECT_THROW(static_cast<void>(MotionProfile::time_scaled({1.0, 2.0, 3.0}, {1.0, 1.0, 1.0}, 0.5)),
               std::invalid_argument);
  // Three knots are enough to travel the whole length.
  const MotionProfile profile = MotionProfile::time_scaled({0.0, 5.0, 10.0}, {1.0, 1.0, 1.0}, 0.5);
  EXPECT_GT(profile.duration(), 0.0);
  EXPECT_NEAR(profile.at(profile.duration()).s, 10.0, 1e-12);
}

TEST(ProfileKind, Names) {
  EXPECT_EQ(to_string(ProfileKind::trapezoidal), "trapezoidal");
  EXPECT_EQ(to_string(ProfileKind::triangular), "triangular");
  EXPECT_EQ(to_string(ProfileKind::time_scaled), "time_scaled");
}

}  // namespace
}  // namespace formation
