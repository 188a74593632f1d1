#include "formation/dds/run_recording.hpp"

#include "formation/dds/recording.hpp"

namespace formation::dds {

struct RunRecording::Parts {
  Parts(const std::filesystem::path& path, const Scenario& scenario, const Plan& plan)
      : recorder(path, scenario, plan), recording(recorder, scenario, plan) {}
  Recorder recorder;
  RunRecorder recording;
};

RunRecording::RunRecording(const std::filesystem::path& path, const Scenario& scenario, const Plan& plan)
    : parts_(std::make_unique<Parts>(path, scenario, plan)) {}

RunRecording::~RunRecording() = default;

void RunRecording::require_within_budget(const Scenario& scenario) { Recorder::require_within_budget(scenario); }

void RunRecording::on_fix(std::size_t robot, const FixSample& fix) { parts_->recording.on_fix(robot, fix); }

void RunRecording::on_measurements(std::size_t robot, double t, const std::optional<WheelSpeeds>& odometry,
                                   std::span<const RangeMeasurement> ranges) {
  parts_->recording.on_measurements(robot, t, odometry, ranges);
}

void RunRecording::on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  parts_->recording.on_step(k, t, robots);
}

void RunRecording::close() { parts_->recorder.close(); }

std::uint64_t RunRecording::messages() const noexcept { return parts_->recorder.messages(); }

std::uint64_t RunRecording::failed() const noexcept { return parts_->recorder.failed(); }

}  // namespace formation::dds
