// The planner's receding-horizon pieces as plain functions
// (mpc/detail/receding_horizon.hpp): the obstacle row of eq. 14 against the
// model rolled out step by step, the stage shift, the rows' sides carried to
// the next step, and the clamped braking command.
#include <mpc/detail/receding_horizon.hpp>
#include <mpc/model.hpp>
#include <mpc/step_result.hpp>

#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <limits>
#include <random>

namespace {

constexpr int kHorizon = 12;
using Vector = Eigen::Matrix<double, 3 * kHorizon, 1>;

}  // namespace

TEST_CASE("receding horizon: an obstacle row is the rolled-out model's distance along n",
          "[receding-horizon]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> any(-2.0, 2.0);
  const double h = 0.2;
  Eigen::Matrix<double, kHorizon, 1> phi;
  for (int d = 0; d < kHorizon; ++d) phi(d) = h * h * (d + 0.5);
  for (int trial = 0; trial < 50; ++trial) {
    mpc::State<double> x0;
    for (int i = 0; i < 6; ++i) x0(i) = any(rng);
    Vector inputs;
    for (int i = 0; i < 3 * kHorizon; ++i) inputs(i) = any(rng);
    mpc::Position<double> normal(any(rng), any(rng), any(rng));
    normal.normalize();
    const mpc::Position<double> centre(any(rng), any(rng), any(rng));
    const double radius = 0.1 + std::abs(any(rng));
    // The oracle: x̂ᵢ₊₁ = A x̂ᵢ + B ûᵢ (eq. 1), one step at a time.
    mpc::State<double> x = x0;
    for (int sample = 1; sample <= kHorizon; ++sample) {
      x = mpc::stepModel<double>(x, inputs.segment<3>(3 * (sample - 1)), h);
      Vector row = Vector::Constant(std::numeric_limits<double>::quiet_NaN());
      const double lower =
          mpc::detail::obstacleRow(phi, sample, normal, centre, radius, x0, h, row);
      INFO("trial " << trial << " sample " << sample);
      const double distance_along_n = normal.dot(x.head<3>() - centre) - radius;
      CHECK(row.dot(inputs) - lower == Approx(distance_along_n).margin(1e-12));
      // Inputs from sample i on cannot move ŷᵢ.
      CHECK(row.tail(3 * (kHorizon - sample)).isZero(0.0));
    }
  }
}

TEST_CASE("receding horizon: stage shifts repeat the last stage and compose",
          "[receding-horizon]") {
  Vector plan;
  for (int i = 0; i < 3 * kHorizon; ++i) plan(i) = i;
  Vector same;
  mpc::detail::shiftStages<3>(plan, 0, kHorizon, same);
  CHECK(same == plan);
  for (int stages = 1; stages <= kHorizon + 2; ++stages) {
    Vector shifted;
    mpc::detail::shiftStages<3>(plan, stages, kHorizon, shifted);
    for (int j = 0; j < kHorizon; ++j) {
      const int from = std::min(j + stages, kHorizon - 1);
      CHECK(shifted.segment<3>(3 * j) == plan.segment<3>(3 * from));
    }
    // Shifting by a, then by b, is shifting by a + b.
    for (int first = 0; first <= stages; ++first) {
      Vector once;
      Vector twice;
      mpc::detail::shiftStages<3>(plan, first, kHorizon, once);
      mpc::detail::shiftStages<3>(once, stages - first, kHorizon, twice);
      CHECK(twice == shifted);
    }
  }
}

TEST_CASE("receding horizon: a row keeps the side of its predecessor at the same time",
          "[receding-horizon]") {
  using Row = mpc::ObstacleRowInfo;
  const std::array<Row, 4> last{Row{0, 3}, Row{1, 3}, Row{0, 5}, Row{1, 7}};
  const std::array<signed char, 4> last_sides{-1, 1, -1, 0};
  const std::array<Row, 4> rows{Row{0, 2}, Row{1, 2}, Row{0, 3}, Row{1, 1}};
  Eigen::Matrix<signed char, 4, 1> sides = Eigen::Matrix<signed char, 4, 1>::Constant(9);
  // One stage later: sample 2 now is sample 3 then.
  mpc::detail::carryRowSides(rows, 4, last, last_sides, 4, 1, sides);
  CHECK(sides(0) == -1);  // (0, 3) then
  CHECK(sides(1) == 1);   // (1, 3) then
  CHECK(sides(2) == 0);   // (0, 4) then: no such row
  CHECK(sides(3) == 0);   // (1, 2) then: no such row
  // Two stages later: (0, 3) now is (0, 5) then.
  sides(3) = 9;
  mpc::detail::carryRowSides(rows, 3, last, last_sides, 4, 2, sides);
  CHECK(sides(0) == 0);
  CHECK(sides(2) == -1);
  CHECK(sides(3) == 9);  // beyond num_rows: untouched
}

TEST_CASE("receding horizon: braking opposes the velocity within the bounds, always finite",
          "[receding-horizon]") {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const mpc::Input<double> lower(-1.0, -2.0, -0.5);
  const mpc::Input<double> upper(1.0, 2.0, 0.5);
  mpc::State<double> x;
  x << 0, 0, 0, 0.2, -3.0, 10.0;
  const mpc::Input<double> u = mpc::detail::brakingInput(x, 0.5, lower, upper);
  CHECK(u(0) == Approx(-0.4));
  CHECK(u(1) == 2.0);   // −v/τ = 6, clamped
  CHECK(u(2) == -0.5);  // −20, clamped
  // Non-finite entries and bounds give 0 there; swapped bounds still clamp.
  const mpc::Input<double> odd_lower(nan, 1.0, -inf);
  const mpc::Input<double> odd_upper(1.0, -1.0, inf);
  const mpc::Input<double> v =
      mpc::detail::clampInput<double>(mpc::Input<double>(nan, 5.0, -7.0), odd_lower, odd_upper);
  CHECK(v.allFinite());
  CHECK(v(0) == 0.0);  // NaN input → 0, within [0, 1]
  CHECK(v(1) == 1.0);  // within [−1, 1]
  CHECK(v(2) == 0.0);  // infinite bounds count as 0
}
