#include "formation/report/run_session.hpp"

#include "formation/report/report.hpp"

namespace formation::report {

namespace {

std::vector<std::string> robot_names(const Plan& plan) {
  std::vector<std::string> names;
  for (const RobotPlan& robot : plan.robots) names.push_back(robot.name);
  return names;
}

std::size_t run_steps(const Scenario& scenario, const Plan& plan) {
  return TimeGrid(run_duration(scenario, plan), scenario.sim.dt).size();
}

// The plan's files go into the stage before robots.csv, so that the stage lists them first.
io::RowSelection staged_rows(const io::ScenarioFile& file, const Plan& plan, io::OutputStage& stage) {
  io::RowSelection rows = io::row_selection(file.output, file.scenario, plan);
  io::write_plan_files(stage, plan, rows);
  return rows;
}

}  // namespace

RunSession::RunSession(const io::ScenarioFile& file, const Plan& plan, bool lookahead_columns)
    : file_(file),
      plan_(plan),
      rows_(io::row_selection(file.output, file.scenario, plan)),
      steps_(run_steps(file.scenario, plan)),
      metrics_(file.scenario, plan),
      csv_(memory_csv_, robot_names(plan), steps_, rows_, lookahead_columns && io::pursues(file.scenario)),
      drawn_(plan, steps_) {}

RunSession::RunSession(const io::ScenarioFile& file, const Plan& plan, io::OutputStage& stage, bool lookahead_columns)
    : file_(file),
      plan_(plan),
      rows_(staged_rows(file, plan, stage)),
      steps_(run_steps(file.scenario, plan)),
      streamed_csv_(std::in_place, stage, "robots.csv", stage.shown_dir()),
      metrics_(file.scenario, plan),
      csv_(streamed_csv_->stream(), robot_names(plan), steps_, rows_, lookahead_columns && io::pursues(file.scenario)),
      drawn_(plan, steps_) {}

void RunSession::on_measurements(std::size_t robot, double t, const std::optional<WheelSpeeds>& odometry,
                                 std::span<const RangeMeasurement> ranges) {
  for (RunObserver* observer : extra_) observer->on_measurements(robot, t, odometry, ranges);
}

void RunSession::on_fix(std::size_t robot, const FixSample& fix) {
  metrics_.on_fix(robot, fix);
  csv_.on_fix(robot, fix);
  drawn_.on_fix(robot, fix);
  for (RunObserver* observer : extra_) observer->on_fix(robot, fix);
}

void RunSession::on_step(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  metrics_.on_step(k, t, robots);
  csv_.on_step(k, t, robots);
  drawn_.on_step(k, t, robots);
  for (RunObserver* observer : extra_) observer->on_step(k, t, robots);
}

std::size_t RunSession::step_parts(std::size_t k, double t, const std::vector<RobotSample>& robots) {
  std::vector<RunObserver*> observers{&metrics_, &csv_, &drawn_};
  observers.insert(observers.end(), extra_.begin(), extra_.end());
  return parts_.ask(observers, k, t, robots);
}

const RunSummary& RunSession::finish() {
  if (!summary_) {
    if (streamed_csv_) streamed_csv_->close();
    summary_ = metrics_.summary();
  }
  return *summary_;
}

io::OutputFiles RunSession::files(const std::optional<std::string>& report_title, const io::OutputFiles& extra) const {
  io::OutputFiles files;
  if (streamed_csv_) {
    files.push_back(io::summary_file(summary()));
  } else {
    files = io::run_files(plan_, memory_csv_.str(), summary(), rows_);
  }
  files.insert(files.end(), extra.begin(), extra.end());
  if (report_title) {
    files.emplace_back("report.html", render_report(run_report_data(file_, plan_, drawn_, summary(), *report_title)));
  }
  return files;
}

}  // namespace formation::report
