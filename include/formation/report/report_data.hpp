#pragma once
// The report's data object (see report/report.js for its layout) from a plan and, for a run, its
// simulation and summary. Long series are decimated for display; the CSV files keep every sample.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "formation/io/scenario_file.hpp"
#include "formation/planning/plan.hpp"
#include "formation/sim/run_observer.hpp"
#include "formation/sim/run_summary.hpp"
#include "formation/sim/simulator.hpp"

namespace formation::report {

/// At most this many points per series in the page, so that a long run stays quick to open.
inline constexpr std::size_t kMaxPointsPerSeries = 2000;
/// The report draws the series of the first this many robots (plan order) and the pairs among them; the
/// summary and the CSV files keep every robot.
inline constexpr std::size_t kMaxDrawnRobots = 50;

/// A plan or run of more than kMaxDrawnRobots robots also carries `swarm`, every robot's pose at a few
/// frames (the playback draws them): at most kMaxSwarmFrames frames, and at most kMaxSwarmNumbers numbers
/// (x, y and heading of each robot at each frame), but at least two frames, the first and the last.
inline constexpr std::size_t kMaxSwarmFrames = 200;
inline constexpr std::size_t kMaxSwarmNumbers = 2'000'000;
/// The swarm's positions are rounded to this many metres and its headings to this many radians.
inline constexpr double kSwarmPositionStep = 1e-3;
inline constexpr double kSwarmHeadingStep = 1e-3;

/// The swarm's frames among `count` steps (or plan samples) of `robots` robots: evenly spaced step
/// numbers, the first and the last included; empty for at most kMaxDrawnRobots robots.
[[nodiscard]] std::vector<std::size_t> swarm_frames(std::size_t count, std::size_t robots);

/// `pose` rounded as the swarm keeps it (kSwarmPositionStep, kSwarmHeadingStep); non-finite values stay so.
[[nodiscard]] Pose2 swarm_pose(const Pose2& pose);

/// The most marks of where the safety filters acted that a report keeps (the first ones; the count is
/// kept whole): each is one stretch of consecutive steps in which a drawn robot's filter changed its command.
inline constexpr std::size_t kMaxSafetyMarks = 1000;

/// One stretch of steps in which a drawn robot's safety filter changed its command: from `start_s` to
/// `end_s` (its last such step), at `where` (its true pose when it began), braked to a stop at some step.
struct SafetyMark {
  std::size_t robot{0};
  double start_s{0.0};
  double end_s{0.0};
  Pose2 where;
  bool blocked{false};
};

/// `file`: the scenario the plan was made from, shown whole (its output keys too).
[[nodiscard]] nlohmann::json plan_report_data(const io::ScenarioFile& file, const Plan& plan, const std::string& title);

/// What the run report draws, kept as the run happens: the drawn robots' steps at the drawn times only (at
/// most kMaxPointsPerSeries of them, evenly spaced, and the last; at most kMaxDrawnRobots robots), and for
/// more robots every robot's true pose at the swarm's frames (swarm_frames, rounded by swarm_pose), so
/// that neither a long run nor a large formation costs it more memory than O(frames × robots).
class DrawnRun final : public RunObserver {
 public:
  /// `steps`: how many steps the run has.
  DrawnRun(const Plan& plan, std::size_t steps);
  void on_fix(std::size_t, const FixSample&) override {}
  void on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) override;
  /// The drawn steps of the drawn robots (their fixes are not kept).
  [[nodiscard]] const SimResult& result() const noexcept { return result_; }
  /// The step number of each drawn step.
  [[nodiscard]] const std::vector<std::size_t>& indices() const noexcept { return indices_; }
  /// The step number of each swarm frame (empty for at most kMaxDrawnRobots robots).
  [[nodiscard]] const std::vector<std::size_t>& swarm_indices() const noexcept { return swarm_indices_; }
  /// The time of each swarm frame recorded so far.
  [[nodiscard]] const std::vector<double>& swarm_times() const noexcept { return swarm_times_; }
  /// Every robot's rounded true pose at each swarm frame recorded so far: frame f, robot r at
  /// [f * robots + r].
  [[nodiscard]] const std::vector<Pose2>& swarm_poses() const noexcept { return swarm_poses_; }
  /// Where and when the drawn robots' safety filters acted: the first kMaxSafetyMarks stretches.
  [[nodiscard]] const std::vector<SafetyMark>& safety_marks() const noexcept { return marks_; }
  /// How many stretches there were, kept or not.
  [[nodiscard]] std::size_t safety_mark_count() const noexcept { return mark_count_; }
  /// The least true distance between any two robots (all of them) at each drawn step; empty for one robot.
  [[nodiscard]] const std::vector<double>& min_distances() const noexcept { return min_distances_; }

 private:
  std::vector<std::size_t> indices_;
  std::size_t next_{0};
  SimResult result_;
  std::vector<std::size_t> swarm_indices_;
  std::size_t swarm_next_{0};
  std::vector<double> swarm_times_;
  std::vector<Pose2> swarm_poses_;
  std::vector<SafetyMark> marks_;
  std::size_t mark_count_{0};
  std::vector<std::optional<std::size_t>> open_marks_;  ///< per drawn robot: its mark while the filter acts
  std::vector<bool> acting_;                            ///< per drawn robot: the filter acted at the last step
  std::vector<double> min_distances_;
  std::vector<Eigen::Vector2d> positions_;  ///< on_step's working memory
};

[[nodiscard]] nlohmann::json run_report_data(const io::ScenarioFile& file, const Plan& plan, const DrawnRun& drawn,
                                             const RunSummary& summary, const std::string& title);

}  // namespace formation::report
