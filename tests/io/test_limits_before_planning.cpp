// What check_before_planning refuses from the scenario alone: the rows of plan.csv (every sample of the
// plan, whatever sim.duration) and robots.csv, and a run's robot-steps, each naming its key and limit.

#include <gtest/gtest.h>

#include <string>

#include "formation/io/run_files.hpp"
#include "support/expect_parameter_error.hpp"

namespace formation::io {
namespace {

TEST(LimitsBeforePlanning, PlanCsvRowsCountEverySampleOfThePlanNotOfTheRun) {
  Scenario scenario;
  scenario.sim.dt = 1e-5;
  scenario.sim.duration = 0.01;  // robots.csv: 1000 steps; plan.csv: every 10 µs of 191.88 s
  test_support::expect_parameter_error([&] { check_before_planning(scenario, 1e12, true); }, "output.rate",
                                       "plan.csv would hold", "(limit 20000000)");
  scenario.output.rate = 100.0;
  EXPECT_NO_THROW(check_before_planning(scenario, 1e12, true));
}

TEST(LimitsBeforePlanning, AGeneratedSwarmIsRefusedForItsRowsWithoutPlanning) {
  Scenario scenario;
  scenario.formation.shape = FormationShape::grid;
  scenario.formation.count = kMaxCount;
  scenario.formation.columns = 200;
  test_support::expect_parameter_error([&] { check_before_planning(scenario, kDefaultMaxSamples, false); },
                                       "output.rate", "plan.csv would hold 959", "(limit 20000000)");
}

TEST(LimitsBeforePlanning, ARunsRobotStepsAreRefusedBeforePlanning) {
  Scenario scenario;
  scenario.sim.duration = 1000.0;
  scenario.output.rate = 1.0;
  test_support::expect_parameter_message(
      [&] { check_before_planning(scenario, 2.8e5, true); }, "sim.duration",
      "a run of 1000 s in steps of 0.01 s for 3 robots would need 300006 samples (limit 280000, raise it with "
      "--max-samples)");
  // A plan does not run: its own 249 457 units (the leader's samples among them) fit.
  EXPECT_NO_THROW(check_before_planning(scenario, 2.8e5, false));
}

TEST(LimitsBeforePlanning, ThePlansOwnBudgetComesFirst) {
  Scenario scenario;
  scenario.sim.dt = 1e-5;  // plan.csv's rows are over too
  try {
    check_before_planning(scenario, 1e7, false);
    ADD_FAILURE() << "accepted";
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), "sim.dt");
    EXPECT_NE(std::string(error.what()).find("sampling the plan would need"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace formation::io
