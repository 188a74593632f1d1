// Plans the paper's default scenario through the installed library and prints what a user checks first.
#include <cstdio>

#include "formation/planning/plan.hpp"

int main() {
  const formation::Plan plan = formation::make_plan(formation::Scenario{});
  std::printf("path length %.3f m, duration %.3f s, %zu robots, feasible: %s\n", plan.leader.arc().length(),
              plan.profile().duration(), plan.robots.size(), plan.feasible() ? "yes" : "no");
  return plan.feasible() && plan.robots.size() == 3 ? 0 : 1;
}
