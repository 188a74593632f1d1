#pragma once
// The data-parallel core of the World (docs/design.md, "The data-parallel core"): every robot's wheel
// drivers, motors, body and encoders as arrays of robots, stepped by SIMD kernels that pick the widest
// instruction set of the processor at run time. World's per-robot calls run the same kernels on a range
// of one robot, so both give the same bits; so does any vector width, thread count or grouping.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "formation/core/kinematics.hpp"
#include "formation/drive/motor.hpp"
#include "formation/drive/wheel_driver.hpp"

namespace formation::kernels {

/// What every robot of a World shares: the simulated drive's exact transition, the drivers' nominal
/// motor and gains (wheel_driver_step's law), dt.
struct DriveConstants {
  double phi[4][4]{};    ///< x⁺ = Φ·x + Γ·u, x = (i_L, i_R, w_L, w_R), DifferentialDrive::phi()
  double gamma[4][2]{};  ///< DifferentialDrive::gamma()
  double radius_left{0.1}, radius_right{0.1};  ///< simulated wheels' radii, m
  double rail_left{24.0}, rail_right{24.0};    ///< simulated motors' supply rails, V
  double wheel_base{0.5};                      ///< m
  MotorParams nominal;                         ///< the drivers' feedforward model
  double inertia_share{0.0};                   ///< body_inertia_share() of the nominal wheel, kg·m²
  WheelPidGains gains;
  bool pid{true};   ///< WheelControlMode::pid, else feedforward only
  double dt{0.01};  ///< s

  DriveConstants() = default;
  DriveConstants(const DifferentialDrive& drive, const WheelDriverParams& driver);
};

/// Every robot's state, one array per quantity (structure of arrays); index = robot.
struct RobotArrays {
  std::vector<double> x, y, heading;                        ///< true pose, m and rad
  std::vector<double> current_left, current_right;          ///< armature currents, A
  std::vector<double> rate_left, rate_right;                ///< wheel rates, rad/s
  std::vector<double> integral_left, integral_right;        ///< PID integrals, V
  std::vector<double> previous_left, previous_right;        ///< PIDs' last measurements, m/s
  std::vector<double> derivative_left, derivative_right;    ///< PIDs' filtered derivatives, m/s²
  std::vector<double> primed_left, primed_right;            ///< 1 once a PID has stored a measurement, else 0
  std::vector<double> held_left, held_right;                ///< wheel setpoints held over the last step, m/s
  std::vector<double> command_v, command_omega;             ///< last (v, ω) received
  std::vector<double> wheels_left, wheels_right, v, omega;  ///< true wheel ground speeds and body velocity

  void resize(std::size_t robots);
  [[nodiscard]] std::size_t size() const noexcept { return x.size(); }
};

/// Robots [begin, end) by one dt: their wheel drivers on the true wheel speeds (wheel_driver_step's law:
/// the nominal feedforward with its rate term, clamped to the rail, plus the PID), the exact motor
/// model (voltages clamped to the rails, a non-finite one taken as 0 V), then the body along the arc of
/// the step's mean speeds (unicycle_arc_step's chord), heading wrapped to (−π, π]. Calls for disjoint
/// ranges may run at the same time.
void advance_robots(const DriveConstants& constants, RobotArrays& robots, std::size_t begin, std::size_t end);

/// The stream of Philox counters each random quantity draws from (counter = (robot, step, stream)).
enum class NoiseStream : std::uint64_t { encoders = 0, uwb_noise = 1, uwb_events = 2 };

/// Counter-based standard normal pairs: pair i is Box–Muller of the Philox4x64-10 block with key
/// (seed, 0) and counter (first_robot + i, step, stream, word), the same for any vector width and any
/// split of the robots between calls. `first` and `second` have the same size.
void normal_pairs(std::uint64_t seed, NoiseStream stream, std::uint64_t step, std::uint64_t word,
                  std::uint64_t first_robot, std::span<double> first, std::span<double> second);

/// Philox4x64-10 uniforms in [0, 1): element i of `a`, `b`, `c` from the first three words of the block of
/// counter (first_robot + i, step, stream, word), key (seed, 0). The spans have the same size.
void uniforms(std::uint64_t seed, NoiseStream stream, std::uint64_t step, std::uint64_t word, std::uint64_t first_robot,
              std::span<double> a, std::span<double> b, std::span<double> c);

/// Distances from tags at (x[i], y[i], z) to `anchor`, √((dx² + dy²) + dz²), into out[i]; spans of one size.
void anchor_distances(std::span<const double> x, std::span<const double> y, double z, const Eigen::Vector3d& anchor,
                      std::span<double> out);

/// Encoder speeds of robots [begin, end) at `step`: the true wheel speeds plus σ·(one normal pair per
/// robot, stream `encoders`), written to out[0 .. end − begin). σ ≤ 0 gives the true speeds.
void encoder_speeds(const RobotArrays& robots, std::uint64_t seed, double sigma, std::uint64_t step, std::size_t begin,
                    std::size_t end, std::span<WheelSpeeds> out);

/// The kernels' sine and cosine (Cody–Waite reduction by π/2, fdlibm's polynomials, products and sums
/// only) and natural logarithm (fdlibm's), elementwise over arrays of the same size, for the tests.
void sin_cos(std::span<const double> x, std::span<double> sin, std::span<double> cos);
void natural_log(std::span<const double> x, std::span<double> out);

/// The instruction set the processor runs the kernels with (Highway's name: AVX2, AVX3, SSE4, ...).
[[nodiscard]] std::string chosen_target();

}  // namespace formation::kernels
