// The drive-train model against an independent brute-force integration of the same physics, the
// closed-form steady state, symmetry and kinematics, and every validation message.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>

#include "formation/core/validation.hpp"
#include "formation/drive/motor.hpp"
#include "support/expect_parameter_error.hpp"
#include "support/seeded_trials.hpp"

namespace formation {
namespace {

using test_support::expect_parameter_error;

constexpr std::uint64_t kSeed = 20210601;
constexpr int kRandomCases = 50;
constexpr double kZohTolerance = 1e-9;  // relative; RK4 with 10 µs sub-steps is ~1e-11 off
constexpr double kSteadyTolerance = 1e-9;

double scaled(std::mt19937_64& rng, double nominal) {
  return nominal * std::uniform_real_distribution<double>(0.5, 2.0)(rng);
}

MotorParams random_motor(std::mt19937_64& rng) {
  const MotorParams nominal;
  MotorParams m;
  m.resistance = scaled(rng, nominal.resistance);
  m.inductance = scaled(rng, nominal.inductance);
  m.torque_constant = scaled(rng, nominal.torque_constant);
  m.backemf_constant = scaled(rng, nominal.backemf_constant);
  m.rotor_inertia = scaled(rng, nominal.rotor_inertia);
  m.viscous_friction = scaled(rng, nominal.viscous_friction);
  m.wheel_radius = scaled(rng, nominal.wheel_radius);
  return m;
}

DriveParams random_drive(std::mt19937_64& rng) {
  const DriveParams nominal;
  DriveParams d;
  d.left = random_motor(rng);
  d.right = random_motor(rng);
  d.body_mass = scaled(rng, nominal.body_mass);
  d.yaw_inertia = scaled(rng, nominal.yaw_inertia);
  d.wheel_base = scaled(rng, nominal.wheel_base);
  return d;
}

/// dx/dt from first principles, solving for the wheel accelerations and both contact forces at once
/// (no mass-matrix elimination): J·ẇ + r·F = Kt·i − b·w per wheel, m·v̇ = F_L + F_R,
/// I·ω̇ = (F_R − F_L)·l/2, v̇ = (r_L·ẇ_L + r_R·ẇ_R)/2, ω̇ = (r_R·ẇ_R − r_L·ẇ_L)/l.
Eigen::Vector4d physics(const DriveParams& d, const Eigen::Vector4d& x, const Eigen::Vector2d& u) {
  const MotorParams* motor[2] = {&d.left, &d.right};
  Eigen::Vector4d dx;
  for (int j = 0; j < 2; ++j) {
    dx(j) = (u(j) - motor[j]->resistance * x(j) - motor[j]->backemf_constant * x(2 + j)) / motor[j]->inductance;
  }
  // Unknowns (ẇ_L, ẇ_R, F_L, F_R).
  const double rl = d.left.wheel_radius;
  const double rr = d.right.wheel_radius;
  const double l = d.wheel_base;
  Eigen::Matrix4d system;
  system << d.left.rotor_inertia, 0.0, rl, 0.0,                    //
      0.0, d.right.rotor_inertia, 0.0, rr,                         //
      d.body_mass * rl / 2.0, d.body_mass * rr / 2.0, -1.0, -1.0,  //
      -d.yaw_inertia * rl / l, d.yaw_inertia * rr / l, l / 2.0, -l / 2.0;
  const Eigen::Vector4d rhs(d.left.torque_constant * x(0) - d.left.viscous_friction * x(2),
                            d.right.torque_constant * x(1) - d.right.viscous_friction * x(3), 0.0, 0.0);
  const Eigen::Vector4d solution = system.fullPivLu().solve(rhs);
  dx(2) = solution(0);
  dx(3) = solution(1);
  return dx;
}

Eigen::Vector4d rk4(const DriveParams& d, Eigen::Vector4d x, const Eigen::Vector2d& u, double dt, int substeps) {
  const double h = dt / substeps;
  for (int k = 0; k < substeps; ++k) {
    const Eigen::Vector4d k1 = physics(d, x, u);
    const Eigen::Vector4d k2 = physics(d, x + 0.5 * h * k1, u);
    const Eigen::Vector4d k3 = physics(d, x + 0.5 * h * k2, u);
    const Eigen::Vector4d k4 = physics(d, x + h * k3, u);
    x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return x;
}

Eigen::Vector2d random_voltages(std::mt19937_64& rng, const DriveParams& d) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  return {unit(rng) * d.left.max_voltage, unit(rng) * d.right.max_voltage};
}

TEST(DifferentialDrive, ZeroOrderHoldMatchesFineRk4OfTheSamePhysics) {
  std::mt19937_64 rng(kSeed);
  for (int c = 0; c < kRandomCases; ++c) {
    const DriveParams d = random_drive(rng);
    const double dt = std::uniform_real_distribution<double>(0.001, 0.02)(rng);
    const DifferentialDrive drive(d, dt);
    std::normal_distribution<double> normal(0.0, 5.0);
    Eigen::Vector4d x(normal(rng), normal(rng), normal(rng), normal(rng));
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d u = random_voltages(rng, d);
      const Eigen::Vector4d expected = rk4(d, x, u, dt, static_cast<int>(std::ceil(dt / 1e-5)));
      const Eigen::Vector4d actual = DifferentialDrive::to_vector(drive.advance(DifferentialDrive::from_vector(x), u));
      ASSERT_LE((actual - expected).norm(), kZohTolerance * (1.0 + expected.norm())) << "case " << c;
      x = expected;
    }
  }
}

TEST(DifferentialDrive, ModelMatrixMatchesFirstPrinciples) {
  test_support::for_seeded_trials(kSeed + 1, kRandomCases, [&](std::mt19937_64& rng, int /*c*/) {
    const DriveParams d = random_drive(rng);
    const DifferentialDrive drive(d, 0.01);
    std::normal_distribution<double> normal(0.0, 5.0);
    const Eigen::Vector4d x(normal(rng), normal(rng), normal(rng), normal(rng));
    const Eigen::Vector2d u = random_voltages(rng, d);
    const Eigen::Vector4d expected = physics(d, x, u);
    EXPECT_LE((drive.derivative(x, u) - expected).norm(), 1e-10 * (1.0 + expected.norm()));
  });
}

TEST(DifferentialDrive, ConstantVoltageReachesClosedFormSteadyState) {
  std::mt19937_64 rng(kSeed + 2);
  for (int c = 0; c < kRandomCases; ++c) {
    const DriveParams d = random_drive(rng);
    // The exact step allows dt = 1 s: 2000 s is ≫ the slowest mechanical time constant (~30 s here).
    const DifferentialDrive drive(d, 1.0);
    const Eigen::Vector2d u = random_voltages(rng, d);
    DriveState state;
    for (int k = 0; k < 2000; ++k) state = drive.advance(state, u);
    const MotorParams* motor[2] = {&d.left, &d.right};
    for (int j = 0; j < 2; ++j) {
      const MotorParams& m = *motor[j];
      // Torque balance Kt·i = b·w with i = (V − Ke·w)/R; the body needs no force at constant speed.
      const double w =
          m.torque_constant * u(j) / (m.resistance * m.viscous_friction + m.torque_constant * m.backemf_constant);
      const double i = (u(j) - m.backemf_constant * w) / m.resistance;
      EXPECT_NEAR(state.wheel_rate(j), w, kSteadyTolerance * (1.0 + std::abs(w))) << "case " << c;
      EXPECT_NEAR(state.current(j), i, kSteadyTolerance * (1.0 + std::abs(i))) << "case " << c;
    }
  }
}

TEST(DifferentialDrive, SymmetricVoltagesOnTwinMotorsDriveStraightAndOppositeOnesSpinInPlace) {
  std::mt19937_64 rng(kSeed + 3);
  for (int c = 0; c < kRandomCases; ++c) {
    DriveParams d = random_drive(rng);
    d.right = d.left;
    const DifferentialDrive drive(d, 0.01);
    const double voltage = random_voltages(rng, d).x();
    DriveState straight;
    DriveState spin;
    for (int k = 0; k < 200; ++k) {
      straight = drive.advance(straight, Eigen::Vector2d(voltage, voltage));
      spin = drive.advance(spin, Eigen::Vector2d(-voltage, voltage));
      ASSERT_NEAR(drive.angular_velocity(straight), 0.0, 1e-12 * (1.0 + std::abs(drive.linear_velocity(straight))));
      ASSERT_NEAR(drive.linear_velocity(spin), 0.0, 1e-12 * (1.0 + std::abs(drive.angular_velocity(spin))));
    }
    EXPECT_GT(std::abs(drive.linear_velocity(straight)), 0.0);
    EXPECT_GT(std::abs(drive.angular_velocity(spin)), 0.0);
  }
}

TEST(DifferentialDrive, WheelAndBodyKinematicsAgree) {
  test_support::for_seeded_trials(kSeed + 4, kRandomCases, [&](std::mt19937_64& rng, int /*c*/) {
    const DriveParams d = random_drive(rng);
    const DifferentialDrive drive(d, 0.01);
    std::normal_distribution<double> normal(0.0, 10.0);
    DriveState state;
    state.wheel_rate = Eigen::Vector2d(normal(rng), normal(rng));
    const double left = d.left.wheel_radius * state.wheel_rate.x();
    const double right = d.right.wheel_radius * state.wheel_rate.y();
    const Eigen::Vector2d speeds = drive.wheel_linear_speeds(state);
    const double v = drive.linear_velocity(state);
    const double w = drive.angular_velocity(state);
    EXPECT_NEAR(speeds.x(), left, 1e-12 * (1.0 + std::abs(left)));
    EXPECT_NEAR(speeds.y(), right, 1e-12 * (1.0 + std::abs(right)));
    // docs/design.md, "Conventions": v_left = v − ω·l/2, v_right = v + ω·l/2.
    EXPECT_NEAR(v - w * d.wheel_base / 2.0, left, 1e-12 * (1.0 + std::abs(left)));
    EXPECT_NEAR(v + w * d.wheel_base / 2.0, right, 1e-12 * (1.0 + std::abs(right)));
  });
}

TEST(DifferentialDrive, ExplicitEulerAtTenMillisecondsWouldDivergeButTheExactStepIsStable) {
  const DifferentialDrive drive(default_simulated_drive(), 0.01);
  const Eigen::Matrix4d euler = Eigen::Matrix4d::Identity() + drive.a() * drive.dt();
  EXPECT_GT(euler.eigenvalues().cwiseAbs().maxCoeff(), 1.0);
  EXPECT_LT(drive.phi().eigenvalues().cwiseAbs().maxCoeff(), 1.0);
}

TEST(DifferentialDrive, VoltagesAreClampedToTheRailAndNonFiniteOnesAreZero) {
  const DriveParams d = default_simulated_drive();
  const DifferentialDrive drive(d, 0.01);
  DriveState state;
  state.wheel_rate = Eigen::Vector2d(3.0, -2.0);
  const DriveState clamped = drive.advance(state, Eigen::Vector2d(1e6, -1e6));
  const DriveState rail = drive.advance(state, Eigen::Vector2d(d.left.max_voltage, -d.right.max_voltage));
  EXPECT_EQ(DifferentialDrive::to_vector(clamped), DifferentialDrive::to_vector(rail));
  const DriveState off = drive.advance(
      state, Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()));
  const DriveState zero = drive.advance(state, Eigen::Vector2d::Zero());
  EXPECT_EQ(DifferentialDrive::to_vector(off), DifferentialDrive::to_vector(zero));
}

TEST(Feedforward, SteadyStateVoltageHoldsTheWheelAtTheRequestedSpeed) {
  std::mt19937_64 rng(kSeed + 5);
  for (int c = 0; c < kRandomCases; ++c) {
    DriveParams d = random_drive(rng);
    d.left.max_voltage = d.right.max_voltage = 1e3;
    const DifferentialDrive drive(d, 1.0);
    std::uniform_real_distribution<double> speed(-2.0, 2.0);
    const Eigen::Vector2d target(speed(rng), speed(rng));
    const Eigen::Vector2d u(steady_state_voltage(d.left, target.x()), steady_state_voltage(d.right, target.y()));
    DriveState state;
    for (int k = 0; k < 2000; ++k) state = drive.advance(state, u);
    EXPECT_NEAR(drive.wheel_linear_speeds(state).x(), target.x(), 1e-9) << "case " << c;
    EXPECT_NEAR(drive.wheel_linear_speeds(state).y(), target.y(), 1e-9) << "case " << c;
  }
}

TEST(Feedforward, AccelerationTermTracksAStraightRamp) {
  const MotorParams motor;
  DriveParams d;
  d.left = d.right = motor;
  const double dt = 0.001;
  const DifferentialDrive drive(d, dt);
  const double acceleration = 1.0;
  const double share = body_inertia_share(d.body_mass, motor.wheel_radius);
  EXPECT_DOUBLE_EQ(share, 0.5 * d.body_mass * motor.wheel_radius * motor.wheel_radius);
  DriveState with_term;
  DriveState without_term;
  for (int k = 0; k < 1000; ++k) {
    const double v_mid = acceleration * (k + 0.5) * dt;
    const double u_with = feedforward_voltage(motor, v_mid, acceleration, share);
    const double u_without = steady_state_voltage(motor, v_mid);
    with_term = drive.advance(with_term, Eigen::Vector2d(u_with, u_with));
    without_term = drive.advance(without_term, Eigen::Vector2d(u_without, u_without));
  }
  // After 1 s the speed should be 1 m/s; only the ~1 ms electrical lag is left with the term.
  EXPECT_NEAR(drive.linear_velocity(with_term), acceleration * 1.0, 0.01);
  EXPECT_LT(drive.linear_velocity(without_term), 0.7);
}

TEST(MotorMismatch, MultipliesEachFieldAndTheDefaultDriveUsesTheDocumentedFactors) {
  const MotorParams nominal;
  const MotorParams left = apply_mismatch(nominal, kLeftMotorMismatch);
  EXPECT_DOUBLE_EQ(left.resistance, 1.5 * 1.15);
  EXPECT_DOUBLE_EQ(left.inductance, nominal.inductance);
  EXPECT_DOUBLE_EQ(left.torque_constant, 0.5 * 0.9);
  EXPECT_DOUBLE_EQ(left.backemf_constant, nominal.backemf_constant);
  EXPECT_DOUBLE_EQ(left.rotor_inertia, 0.02 * 1.2);
  EXPECT_DOUBLE_EQ(left.viscous_friction, 0.02 * 1.5);
  EXPECT_DOUBLE_EQ(left.wheel_radius, nominal.wheel_radius);
  EXPECT_DOUBLE_EQ(left.max_voltage, nominal.max_voltage);
  const DriveParams drive = default_simulated_drive();
  EXPECT_DOUBLE_EQ(drive.left.resistance, left.resistance);
  EXPECT_DOUBLE_EQ(drive.right.resistance, 1.5 * 0.9);
  EXPECT_DOUBLE_EQ(drive.right.torque_constant, 0.5 * 1.05);
  EXPECT_DOUBLE_EQ(drive.right.viscous_friction, 0.02 * 0.7);
  EXPECT_DOUBLE_EQ(drive.right.rotor_inertia, 0.02 * 0.9);
  EXPECT_NO_THROW(drive.validate("drive"));
  EXPECT_NO_THROW(kLeftMotorMismatch.validate("left_mismatch"));
  EXPECT_NO_THROW(kRightMotorMismatch.validate("right_mismatch"));
}

// A motor's constants, with the factor of each that a mismatch scales (none for the wheel and the supply).
struct MotorField {
  const char* name;
  double MotorParams::*nominal;
  double MotorMismatch::*factor;
};
constexpr MotorField kMotorFields[] = {
    {"resistance", &MotorParams::resistance, &MotorMismatch::resistance},
    {"inductance", &MotorParams::inductance, &MotorMismatch::inductance},
    {"torque_constant", &MotorParams::torque_constant, &MotorMismatch::torque_constant},
    {"backemf_constant", &MotorParams::backemf_constant, &MotorMismatch::backemf_constant},
    {"rotor_inertia", &MotorParams::rotor_inertia, &MotorMismatch::rotor_inertia},
    {"viscous_friction", &MotorParams::viscous_friction, &MotorMismatch::viscous_friction},
    {"wheel_radius", &MotorParams::wheel_radius, nullptr},
    {"max_voltage", &MotorParams::max_voltage, nullptr},
};

TEST(MotorValidation, EveryMotorFieldMustBePositiveAndFinite) {
  for (const MotorField& field : kMotorFields) {
    const std::string key = std::string("motor.") + field.name;
    MotorParams m;
    m.*field.nominal = -0.25;
    expect_parameter_error([&] { m.validate("motor"); }, key, "-0.25", "greater than 0");
    m.*field.nominal = 0.0;
    expect_parameter_error([&] { m.validate("motor"); }, key, "0", "greater than 0");
    m.*field.nominal = std::numeric_limits<double>::quiet_NaN();
    expect_parameter_error([&] { m.validate("motor"); }, key, "nan", "not a finite number");
  }
  EXPECT_NO_THROW(MotorParams{}.validate("motor"));
}

TEST(MotorValidation, EveryMismatchFactorMustBePositive) {
  for (const MotorField& field : kMotorFields) {
    if (field.factor == nullptr) continue;
    MotorMismatch m;
    m.*field.factor = -1.5;
    expect_parameter_error([&] { m.validate("mismatch.left"); }, std::string("mismatch.left.") + field.name, "-1.5",
                           "greater than 0");
  }
}

TEST(MotorValidation, DriveFieldsAndTheStepAreCheckedAtConstruction) {
  const std::pair<const char*, double DriveParams::*> fields[] = {
      {"body_mass", &DriveParams::body_mass},
      {"yaw_inertia", &DriveParams::yaw_inertia},
      {"wheel_base", &DriveParams::wheel_base},
  };
  for (const auto& [name, member] : fields) {
    DriveParams d;
    d.*member = -3.0;
    expect_parameter_error([&] { d.validate("robot"); }, std::string("robot.") + name, "-3", "greater than 0");
    expect_parameter_error([&] { const DifferentialDrive drive(d, 0.01); }, std::string("drive.") + name, "-3",
                           "greater than 0");
  }
  DriveParams d;
  d.right.inductance = -0.002;
  expect_parameter_error([&] { const DifferentialDrive drive(d, 0.01); }, "drive.right.inductance", "-0.002",
                         "greater than 0");
  d = DriveParams{};
  d.left.wheel_radius = 0.0;
  expect_parameter_error([&] { d.validate("robot"); }, "robot.left.wheel_radius", "0", "greater than 0");
  expect_parameter_error([] { const DifferentialDrive drive(DriveParams{}, 0.0); }, "drive.dt", "0", "greater than 0");
  expect_parameter_error([] { const DifferentialDrive drive(DriveParams{}, std::numeric_limits<double>::infinity()); },
                         "drive.dt", "inf", "not a finite number");
}

}  // namespace
}  // namespace formation
