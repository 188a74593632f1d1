#pragma once
// `formation run --record FILE.mcap` (docs/dds.md, "Recording") behind a narrow interface: the command
// records through it without seeing the Cyclone-generated message types, which stay private to the dds
// target (recording.hpp holds the recorder itself).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include "formation/planning/plan.hpp"
#include "formation/sim/run_observer.hpp"
#include "formation/sim/scenario.hpp"

namespace formation::dds {

/// The topics `formation launch --record` writes, from the single process's steps (a Recorder and its
/// RunRecorder).
class RunRecording final : public RunObserver {
 public:
  /// Throws ParameterError("--record", …) as Recorder's constructor. Both must outlive it.
  RunRecording(const std::filesystem::path& path, const Scenario& scenario, const Plan& plan);
  ~RunRecording() override;

  /// Before planning: throws ParameterError("--record", …) when a recording of the scenario's run would be
  /// over Recorder's budget (Recorder::require_within_budget(scenario)).
  static void require_within_budget(const Scenario& scenario);
  RunRecording(const RunRecording&) = delete;
  RunRecording& operator=(const RunRecording&) = delete;

  void on_fix(std::size_t robot, const FixSample& fix) override;
  void on_measurements(std::size_t robot, double t, const std::optional<WheelSpeeds>& odometry,
                       std::span<const RangeMeasurement> ranges) override;
  void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) override;

  /// Writes the summary and closes the file. Throws record::McapError on an I/O error.
  void close();
  [[nodiscard]] std::uint64_t messages() const noexcept;
  /// Messages that could not be written.
  [[nodiscard]] std::uint64_t failed() const noexcept;

 private:
  struct Parts;
  std::unique_ptr<Parts> parts_;
};

}  // namespace formation::dds
