// Plans the paper's default scenario through the installed library and prints what a user checks first.
#include <cstdio>

#include "formation/planning/plan.hpp"
#include "formation/sim/scenario.hpp"

int main() {
  const formation::Plan plan = formation::plan_scenario(formation::Scenario{});
  const bool drivable = plan.is_drivable();
  std::printf("path length %.3f m, duration %.3f s, %zu robots, drivable: %s\n", plan.leader.arc().length(),
              plan.profile().duration(), plan.robots.size(), drivable ? "yes" : "no");
  return drivable && plan.robots.size() == 3 ? 0 : 1;
}
