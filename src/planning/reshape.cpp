#include "formation/planning/reshape.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "formation/core/validation.hpp"
#include "formation/planning/obstacles.hpp"

namespace formation {

SmoothStep smooth_step(double tau) {
  const double x = std::clamp(tau, 0.0, 1.0);
  const double x2 = x * x;
  return {x2 * x * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * (1.0 - x) * (1.0 - x),
          60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)};
}

OffsetSchedule::OffsetSchedule(const Eigen::Vector2d& initial, std::vector<OffsetMove> moves)
    : initial_(initial), moves_(std::move(moves)) {
  Eigen::Vector2d at = initial_;
  double end = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < moves_.size(); ++k) {
    const OffsetMove& move = moves_[k];
    if (!(move.duration_s > 0.0) || !(move.start_s >= end) || move.from != at) {
      throw std::invalid_argument("OffsetSchedule: move " + std::to_string(k) +
                                  " must start where and after the one before it ends, with a positive duration");
    }
    end = move.start_s + move.duration_s;
    at = move.to;
  }
}

OffsetMotion OffsetSchedule::at(double t) const {
  OffsetMotion motion{initial_, Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  for (const OffsetMove& move : moves_) {
    if (t <= move.start_s) break;
    if (t >= move.start_s + move.duration_s) {
      motion.offset = move.to;
      continue;
    }
    const SmoothStep q = smooth_step((t - move.start_s) / move.duration_s);
    const Eigen::Vector2d span = move.to - move.from;
    motion.offset = move.from + q.value * span;
    motion.rate = q.rate / move.duration_s * span;
    motion.accel = q.accel / (move.duration_s * move.duration_s) * span;
    break;
  }
  return motion;
}

OffsetMotion offset_along_path(const OffsetMotion& motion, double v, double a) {
  if (!(v > 0.0)) return {motion.offset, Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  const Eigen::Vector2d first = motion.rate / v;
  return {motion.offset, first, (motion.accel - a * first) / (v * v)};
}

std::vector<std::size_t> assign_places(const std::vector<Eigen::Vector2d>& from, const std::vector<Eigen::Vector2d>& to) {
  const std::size_t n = from.size();
  if (to.size() != n || n > kMaxReshapeFollowers) {
    throw std::invalid_argument("assign_places: " + std::to_string(n) + " followers and " + std::to_string(to.size()) +
                                " places; they must agree and be at most " + std::to_string(kMaxReshapeFollowers));
  }
  // Kuhn–Munkres with row and column potentials u, v over 1-based indices (column 0 is the virtual start):
  // each row is added by a shortest augmenting path in the reduced costs, O(n²) per row.
  const auto cost = [&](std::size_t i, std::size_t j) { return (from[i - 1] - to[j - 1]).squaredNorm(); };
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0.0), v(n + 1, 0.0);
  std::vector<std::size_t> row_of(n + 1, 0), way(n + 1, 0);
  for (std::size_t i = 1; i <= n; ++i) {
    row_of[0] = i;
    std::size_t column = 0;
    std::vector<double> least(n + 1, kInfinity);
    std::vector<bool> used(n + 1, false);
    do {
      used[column] = true;
      const std::size_t row = row_of[column];
      double delta = kInfinity;
      std::size_t next = 0;
      for (std::size_t j = 1; j <= n; ++j) {
        if (used[j]) continue;
        const double reduced = cost(row, j) - u[row] - v[j];
        if (reduced < least[j]) {
          least[j] = reduced;
          way[j] = column;
        }
        if (least[j] < delta) {
          delta = least[j];
          next = j;
        }
      }
      for (std::size_t j = 0; j <= n; ++j) {
        if (used[j]) {
          u[row_of[j]] += delta;
          v[j] -= delta;
        } else {
          least[j] -= delta;
        }
      }
      column = next;
    } while (row_of[column] != 0);
    do {
      const std::size_t previous = way[column];
      row_of[column] = row_of[previous];
      column = previous;
    } while (column != 0);
  }
  std::vector<std::size_t> place(n);
  for (std::size_t j = 1; j <= n; ++j) place[row_of[j] - 1] = j - 1;
  return place;
}

double transition_distance(const Eigen::Vector2d& a_i, const Eigen::Vector2d& b_i, const Eigen::Vector2d& a_j,
                           const Eigen::Vector2d& b_j) {
  // Their difference moves along the straight line a_i − a_j → b_i − b_j with the same smooth step.
  return segment_distance(Eigen::Vector2d::Zero(), a_i - a_j, b_i - b_j);
}

TransitionApproach closest_during_transition(const std::vector<Eigen::Vector2d>& from,
                                             const std::vector<Eigen::Vector2d>& to) {
  TransitionApproach best{0, 0, std::numeric_limits<double>::infinity()};
  for (std::size_t i = 0; i < from.size(); ++i) {
    for (std::size_t j = i + 1; j < from.size(); ++j) {
      const double distance = transition_distance(from[i], to[i], from[j], to[j]);
      if (distance < best.distance_m) best = {i, j, distance};
    }
  }
  return best;
}

std::vector<Eigen::Vector2d> shape_places(const ShapeSpec& shape, const std::vector<Eigen::Vector2d>& own,
                                          double spacing, const std::string& key) {
  const std::size_t count = own.size();
  std::vector<Eigen::Vector2d> places;
  switch (shape.kind) {
    case ShapeSpec::Kind::formation: return own;
    case ShapeSpec::Kind::column:
      for (std::size_t k = 1; k <= count; ++k) places.emplace_back(-spacing * static_cast<double>(k), 0.0);
      return places;
    case ShapeSpec::Kind::line:
      // As formation.shape: line places them, alternately left and right.
      for (std::size_t k = 1; k <= count; ++k) {
        places.emplace_back(0.0, (k % 2 == 1 ? 1.0 : -1.0) * spacing * static_cast<double>((k + 1) / 2));
      }
      return places;
    case ShapeSpec::Kind::listed: break;
  }
  if (shape.places.size() != count) {
    throw ParameterError(key, std::to_string(shape.places.size()) + " places given for the leader's " +
                                  std::to_string(count) + " followers; list one [x, y] for each");
  }
  return shape.places;
}

std::string shape_name(const ShapeSpec& shape) {
  switch (shape.kind) {
    case ShapeSpec::Kind::formation: return "formation";
    case ShapeSpec::Kind::column: return "column";
    case ShapeSpec::Kind::line: return "line";
    case ShapeSpec::Kind::listed: break;
  }
  return "listed";
}

}  // namespace formation
