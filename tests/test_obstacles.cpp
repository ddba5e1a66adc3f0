// <mpc/obstacles.hpp> and the planner's on-demand obstacle rows (eq. 12–15):
// the tangent-plane normal and its d ≈ 0 fallback, conservativeness, and the
// rows the planner adds — which samples, linearised where, at which horizon
// index (same absolute time as the previous plan's colliding sample).

#include <mpc/obstacles.hpp>
#include <mpc/planner.hpp>

#include <catch2/catch.hpp>

#include "planner_test_utils.hpp"

#include <array>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <utility>
#include <vector>

using plantest::Vector3;
using plantest::Vector6;
using Position = mpc::Position<double>;

TEST_CASE("obstacles: tangentNormal is the unit offset and returns the distance", "[obstacles]") {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    const Position centre = plantest::randomVector(rng, 3, 2.0);
    const Position point = centre + Position(plantest::randomVector(rng, 3, 1.0));
    Position normal;
    const double d = mpc::tangentNormal<double>(point, centre, Position::UnitX(), normal);
    CHECK(d == Approx((point - centre).norm()).epsilon(1e-15));
    CHECK(normal.norm() == Approx(1.0).epsilon(1e-15));
    CHECK((normal - (point - centre) / d).cwiseAbs().maxCoeff() < 1e-15);
  }
}

TEST_CASE("obstacles: tangentNormal at the centre uses the fallback direction", "[obstacles]") {
  const Position centre(0.5, -1.0, 0.75);
  Position normal;
  SECTION("d = 0: the fallback, normalised") {
    const double d = mpc::tangentNormal<double>(centre, centre, Position(0, 3, 4), normal);
    CHECK(d == 0.0);
    CHECK((normal - Position(0, 0.6, 0.8)).cwiseAbs().maxCoeff() < 1e-15);
  }
  SECTION("d far below 1e-9·(1 + ‖O‖): still the fallback") {
    const Position point = centre + Position(1e-12, -1e-12, 0);
    mpc::tangentNormal<double>(point, centre, Position(-2, 0, 0), normal);
    CHECK((normal - Position(-1, 0, 0)).cwiseAbs().maxCoeff() < 1e-15);
  }
  SECTION("d = 0 and a zero fallback: +z, a defined direction") {
    mpc::tangentNormal<double>(centre, centre, Position::Zero(), normal);
    CHECK((normal - Position::UnitZ()).cwiseAbs().maxCoeff() == 0.0);
  }
  SECTION("just above the threshold the offset's own direction is used") {
    const Position point = centre + Position(0, 0, -1e-6);
    mpc::tangentNormal<double>(point, centre, Position::UnitX(), normal);
    CHECK((normal - Position(0, 0, -1)).cwiseAbs().maxCoeff() < 1e-9);
  }
  SECTION("NaN-free: the normal is finite and unit in every case") {
    for (const Position& fb : {Position(0, 0, 0), Position(1e-30, 0, 0), Position(7, 7, 7)}) {
      mpc::tangentNormal<double>(centre, centre, fb, normal);
      CHECK(normal.allFinite());
      CHECK(normal.norm() == Approx(1.0));
    }
  }
}

TEST_CASE("obstacles: the tangent row is conservative and equals the paper's row", "[obstacles]") {
  // Paper (eq. 15): vᵀy ≥ r·d − d² + vᵀŷ with v = ŷ − O, d = ‖v‖. Library:
  // nᵀ(y − O) ≥ r with n = v/d. They differ by the factor d > 0:
  //     vᵀy − (r·d − d² + vᵀŷ) = d·(nᵀ(y − O) − r).
  // Any y meeting it is at least r from O because ‖y − O‖ ≥ nᵀ(y − O).
  std::mt19937 rng(12);
  int satisfied = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const Position centre = plantest::randomVector(rng, 3, 1.0);
    const double r = plantest::uniform(rng, 0.05, 0.6);
    const Position lin = centre + Position(plantest::randomVector(rng, 3, 0.6));  // ŷ[j|k−1]
    const Position y = centre + Position(plantest::randomVector(rng, 3, 1.2));    // candidate
    Position n;
    const double d = mpc::tangentNormal<double>(lin, centre, Position::UnitX(), n);
    if (d < 1e-6) continue;
    const Position v = lin - centre;
    const double paper = v.dot(y) - (r * d - d * d + v.dot(lin));
    const double library = n.dot(y - centre) - r;
    REQUIRE(paper == Approx(d * library).margin(1e-12));
    if (library >= 0.0) {
      ++satisfied;
      REQUIRE((y - centre).norm() >= r - 1e-12);
    }
  }
  CHECK(satisfied > 1000);
  // The plane touches the sphere at O + r·n, where its normal is the radius.
  const Position centre(0.1, 0.2, 0.3);
  Position n;
  mpc::tangentNormal<double>(Position(1, 1, 1), centre, Position::UnitX(), n);
  const Position touch = centre + 0.25 * n;
  CHECK(n.dot(touch - centre) == Approx(0.25));
  CHECK((touch - centre).norm() == Approx(0.25));
}

TEST_CASE("obstacles: isValid refuses non-finite values and non-positive radii", "[obstacles]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  mpc::Obstacle<double> ok;
  ok.centre = Position(0, 0, 0.75);
  CHECK(mpc::isValid(ok));
  auto bad = ok;
  bad.centre(1) = nan;
  CHECK_FALSE(mpc::isValid(bad));
  bad = ok;
  bad.velocity(2) = inf;
  CHECK_FALSE(mpc::isValid(bad));
  bad = ok;
  bad.radius = 0.0;
  CHECK_FALSE(mpc::isValid(bad));
  bad.radius = -0.1;
  CHECK_FALSE(mpc::isValid(bad));
  bad.radius = nan;
  CHECK_FALSE(mpc::isValid(bad));
  bad.radius = inf;
  CHECK_FALSE(mpc::isValid(bad));
}

namespace {

constexpr int kN = 10;
using Planner10 = mpc::Planner<kN>;

// A vehicle flying straight along +x at 1 m/s through (0, 0, 1) with a
// matching reference: the first (obstacle-free) plan is the straight line
// ŷ[i|0] = (0.2 i, 0, 1). The second step is fed exactly x̂[1|0], so APS
// plans from it and its plan covers the same absolute times shifted by one.
// The rows of eq. 12-15 enforce r itself with continuous clearance off (its
// inflated radius has tests of its own below).
struct StraightLine {
  mpc::PlannerConfig<double> config;
  std::unique_ptr<Planner10> planner;
  Vector6 x0 = (Vector6() << 0, 0, 1, 1, 0, 0).finished();
  Eigen::Matrix<double, 6, kN> first_plan;

  explicit StraightLine(mpc::ObstacleRowPolicy policy = mpc::ObstacleRowPolicy::EveryCollision,
                        double margin = 0.05, bool continuous = false) {
    config.row_policy = policy;
    config.activation_margin = margin;
    config.continuous_clearance = continuous;
    planner = std::make_unique<Planner10>(config);
  }
  Eigen::Matrix<double, 3, kN> reference(int step) const {
    return plantest::straightReference<kN>(x0.head<3>(), x0.tail<3>(), config.sampling_time,
                                           step * config.sampling_time);
  }
  void firstStep() {
    REQUIRE(planner->step(x0, reference(0)) == mpc::PlannerStatus::Success);
    REQUIRE(planner->result().num_rows == 0);
    first_plan = planner->result().predicted_states;
    // The unconstrained optimum is (numerically) the straight line.
    for (int i = 0; i < kN; ++i) {
      REQUIRE((first_plan.col(i).head<3>() - Vector3(0.2 * (i + 1), 0, 1)).norm() < 1e-9);
    }
  }
  Position planned(int i) const { return first_plan.col(i - 1).head<3>(); }  // ŷ[i|0]
  mpc::PlannerStatus secondStep(const std::vector<mpc::Obstacle<double>>& obstacles) {
    REQUIRE(planner->setObstacles(obstacles) == mpc::PlannerSetupStatus::Success);
    const Vector6 fed = first_plan.col(0);
    return planner->step(fed, reference(1));
  }
  // ŷ[i|1], the second plan's sample i.
  Position now(int i) const { return planner->result().predicted_states.col(i - 1).head<3>(); }
};

mpc::Obstacle<double> sphere(const Position& centre, double radius,
                             const Position& velocity = Position::Zero()) {
  mpc::Obstacle<double> o;
  o.centre = centre;
  o.radius = radius;
  o.velocity = velocity;
  return o;
}

// The rows the planner should collect at the second step (docs/design.md §2): for
// current sample i the linearisation point is the previous plan's sample
// i + 1 (same absolute time), or for i = N the previous last sample moved one
// step at its velocity; a row when within radius + margin of the centre at
// that sample, the earliest only under FirstCollision.
std::vector<std::pair<int, int>> expectedRows(const StraightLine& line,
                                              const std::vector<mpc::Obstacle<double>>& obs) {
  std::vector<std::pair<int, int>> rows;
  const double h = line.config.sampling_time;
  for (int o = 0; o < static_cast<int>(obs.size()); ++o) {
    for (int i = 1; i <= kN; ++i) {
      const Position point =
          i < kN ? line.planned(i + 1)
                 : Position(line.planned(kN) + h * line.first_plan.col(kN - 1).tail<3>());
      const Position centre = obs[o].centre + i * h * obs[o].velocity;
      if ((point - centre).norm() < obs[o].radius + line.config.activation_margin) {
        rows.emplace_back(o, i);
        if (line.config.row_policy == mpc::ObstacleRowPolicy::FirstCollision) break;
      }
    }
  }
  return rows;
}

void checkRowsMatch(const StraightLine& line, const std::vector<std::pair<int, int>>& expected) {
  const auto& res = line.planner->result();
  REQUIRE(res.num_rows >= static_cast<int>(expected.size()));
  for (std::size_t k = 0; k < expected.size(); ++k) {
    CAPTURE(k);
    CHECK(res.rows[k].obstacle == expected[k].first);
    CHECK(res.rows[k].sample == expected[k].second);
  }
}

// Rebuilds row k of the last hard QP (Planner::lastQp()) from its meaning,
// nᵀ(ŷᵢ(Û) − Oᵢ) ≥ r with ŷᵢ(Û) linear in Û, by rolling the model from the fed
// state: a = nᵀ∂ŷᵢ/∂Û (columns by unit inputs from rest at the origin) and
// lA = r + nᵀ(Oᵢ − ŷᵢ(0)). n is the tangent normal at the linearisation point.
void checkRowReconstruction(const StraightLine& line, int k, const Position& point,
                            const mpc::Obstacle<double>& obstacle) {
  const auto& res = line.planner->result();
  const auto qp = line.planner->lastQp();
  REQUIRE(qp.rows.rows() == res.num_rows);
  REQUIRE(qp.rows.cols() == 3 * kN);
  const int i = res.rows[static_cast<std::size_t>(k)].sample;
  const double h = line.config.sampling_time;
  const Position centre = obstacle.centre + i * h * obstacle.velocity;
  Position n;
  mpc::tangentNormal<double>(point, centre, Position(res.smoothing.fed_state.head<3>() - centre),
                             n);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(3 * kN);
  const Position free = plantest::rollStates(res.smoothing.fed_state, zero, h).col(i - 1).head<3>();
  double worst = 0.0;
  for (int c = 0; c < 3 * kN; ++c) {
    Eigen::VectorXd e = zero;
    e(c) = 1.0;
    const Position response = plantest::rollStates(Vector6::Zero(), e, h).col(i - 1).head<3>();
    worst = std::max(worst, std::abs(qp.rows(k, c) - n.dot(response)));
  }
  CAPTURE(k, i);
  CHECK(worst < 1e-12);
  CHECK(qp.row_lower(k) == Approx(obstacle.radius + n.dot(centre - free)).margin(1e-12));
  CHECK(qp.row_upper(k) == std::numeric_limits<double>::infinity());
}

}  // namespace

TEST_CASE("obstacles: a colliding ŷ[j|k−1] gives a row on sample j−1 of step k",
          "[obstacles][planner]") {
  const int j = GENERATE(2, 3, 5, 8, kN);
  CAPTURE(j);
  StraightLine line;
  line.firstStep();
  // A small sphere 4 cm off the previous plan's sample j: only that sample is
  // within r + margin = 0.1 m (the samples are 0.2 m apart). The row asks for
  // a 1 cm sideways move, which even sample 1 can make (½h²·1 m/s² = 2 cm).
  const double r = 0.05;
  const Position centre = line.planned(j) + Position(0, 0.04, 0);
  const auto status = line.secondStep({sphere(centre, r)});
  CHECK(status == mpc::PlannerStatus::Success);
  const auto& res = line.planner->result();
  REQUIRE(res.num_rows >= 1);
  CHECK(res.rows[0].obstacle == 0);
  CHECK(res.rows[0].sample == j - 1);
  checkRowsMatch(line, expectedRows(line, {sphere(centre, r)}));

  // The row is the tangent plane of ‖y − O‖ = r at the linearisation point
  // ŷ[j|k−1]: n = (ŷ[j|k−1] − O)/d = (0, −1, 0). Unconstrained, ŷ[j−1|k] would
  // sit at y = 0, inside; so the row is active: nᵀ(ŷ[j−1|k] − O) = r.
  Position n;
  mpc::tangentNormal<double>(line.planned(j), centre, Position::UnitX(), n);
  REQUIRE((n - Position(0, -1, 0)).norm() < 1e-9);
  const Position y = line.now(j - 1);
  CHECK(n.dot(y - centre) == Approx(r).margin(1e-7));
  CHECK((y - centre).norm() >= r - 1e-9);  // conservative: outside the sphere
  CHECK(res.min_clearance >= -1e-7);
  checkRowReconstruction(line, 0, line.planned(j), sphere(centre, r));
}

TEST_CASE("obstacles: the previous plan's last sample is extrapolated for sample N",
          "[obstacles][planner]") {
  StraightLine line;
  line.firstStep();
  // Same absolute time as current sample N: ŷ[N|k−1] + h·v̂[N|k−1] = (0.2(N+1), 0, 1).
  const Position extrapolated = line.planned(kN) + 0.2 * line.first_plan.col(kN - 1).tail<3>();
  REQUIRE((extrapolated - Position(0.2 * (kN + 1), 0, 1)).norm() < 1e-9);
  const Position centre = extrapolated + Position(0, 0.02, 0);
  line.secondStep({sphere(centre, 0.05)});
  const auto& res = line.planner->result();
  REQUIRE(res.num_rows >= 1);
  CHECK(res.rows[0].sample == kN);
  CHECK(res.status == mpc::PlannerStatus::Success);
  CHECK(line.now(kN)(1) == Approx(0.02 - 0.05).margin(1e-7));
}

TEST_CASE("obstacles: previous sample 1 is the current position and gets no row",
          "[obstacles][planner]") {
  StraightLine line;
  line.firstStep();
  // ŷ[1|k−1] is the fed position itself (index 0 of step k, which no input
  // moves). Put a sphere so that it is within r + margin but outside r.
  const Position centre = line.planned(1) + Position(0, 0.07, 0);
  const auto status = line.secondStep({sphere(centre, 0.05)});
  CHECK(status == mpc::PlannerStatus::Success);
  CHECK(line.planner->result().num_rows == 0);
}

TEST_CASE("obstacles: first step linearises at the unforced prediction C A^i x₀",
          "[obstacles][planner]") {
  StraightLine line;
  // Unforced: sample i at x₀ + i h v = (0.2 i, 0, 1). A sphere at sample 5's.
  const Position centre(1.0, 0.02, 1.0);
  REQUIRE(line.planner->setObstacles(std::vector<mpc::Obstacle<double>>{sphere(centre, 0.05)}) ==
          mpc::PlannerSetupStatus::Success);
  CHECK(line.planner->step(line.x0, line.reference(0)) == mpc::PlannerStatus::Success);
  const auto& res = line.planner->result();
  REQUIRE(res.num_rows >= 1);
  CHECK(res.rows[0].sample == 5);
  const Position y = res.predicted_states.col(4).head<3>();
  CHECK(y(1) == Approx(0.02 - 0.05).margin(1e-7));
}

TEST_CASE("obstacles: every-collision and first-collision row sets", "[obstacles][planner]") {
  const auto policy =
      GENERATE(mpc::ObstacleRowPolicy::EveryCollision, mpc::ObstacleRowPolicy::FirstCollision);
  INFO("policy " << mpc::toString(policy));
  StraightLine line(policy);
  line.firstStep();
  // The paper's radius a little off the line: previous samples 4, 5, 6
  // (x = 0.8, 1.0, 1.2) are within 0.3 m, so current samples 3, 4, 5.
  const std::vector<mpc::Obstacle<double>> obs{sphere(Position(1.0, 0.03, 1.0), 0.25)};
  line.secondStep(obs);
  const auto expected = expectedRows(line, obs);
  if (policy == mpc::ObstacleRowPolicy::EveryCollision) {
    REQUIRE(expected == std::vector<std::pair<int, int>>{{0, 3}, {0, 4}, {0, 5}});
  } else {
    REQUIRE(expected == std::vector<std::pair<int, int>>{{0, 3}});
  }
  checkRowsMatch(line, expected);
  const auto& res = line.planner->result();
  INFO("status " << mpc::toString(res.status) << ", rows " << res.num_rows << ", min clearance "
                 << res.min_clearance);
  // Each collected row holds at the plan: nᵀ(ŷ[i|k] − O) ≥ r with n from ŷ[i+1|k−1].
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const auto& row = expected[k];
    Position n;
    mpc::tangentNormal<double>(line.planned(row.second + 1), obs[0].centre, Position::UnitX(), n);
    CHECK(n.dot(line.now(row.second) - obs[0].centre) >= 0.25 - 1e-7);
    if (res.fallback == mpc::Fallback::None) {
      checkRowReconstruction(line, static_cast<int>(k), line.planned(row.second + 1), obs[0]);
    }
  }
  // Success means every sample is outside the sphere by the exact distance
  // (refinement rows are appended after the collected ones when needed).
  if (res.status == mpc::PlannerStatus::Success) {
    for (int i = 1; i <= kN; ++i) CHECK((line.now(i) - obs[0].centre).norm() >= 0.25 - 1e-6);
  }
}

TEST_CASE("obstacles: a moving obstacle is linearised at its centre at that sample",
          "[obstacles][planner]") {
  StraightLine line;
  line.firstStep();
  const double h = line.config.sampling_time;
  const Position velocity(0, 0.5, 0);
  // At sample 4 of step 1 the centre is c + 4h·w = ŷ[5|0] + (0, 0.02, 0).
  const Position target = line.planned(5) + Position(0, 0.02, 0);
  const Position c = target - 4 * h * velocity;
  const std::vector<mpc::Obstacle<double>> obs{sphere(c, 0.05, velocity)};
  CHECK(line.secondStep(obs) == mpc::PlannerStatus::Success);
  const auto& res = line.planner->result();
  REQUIRE(res.num_rows >= 1);
  CHECK(res.rows[0].sample == 4);
  checkRowsMatch(line, expectedRows(line, obs));
  CHECK(line.now(4)(1) == Approx(0.02 - 0.05).margin(1e-7));
  checkRowReconstruction(line, 0, line.planned(5), obs[0]);
  // Documented: the planner keeps the set as given, stamped with the time
  // of the step that first used it, and places it at each step's time.
  CHECK(line.planner->obstacle(0).centre == c);
  REQUIRE(line.planner->obstacle(0).time.has_value());
  CHECK(*line.planner->obstacle(0).time == line.planner->time());
  CHECK(line.planner->obstacleCentre(0) == c);
}

TEST_CASE("obstacles: linearisation point at the centre (d = 0) pushes along the fed offset",
          "[obstacles][planner]") {
  StraightLine line;
  line.firstStep();
  const Position centre = line.planned(5);  // exactly on ŷ[5|0]
  const double r = 0.05;
  const auto status = line.secondStep({sphere(centre, r)});
  const auto& res = line.planner->result();
  REQUIRE(res.num_rows >= 1);
  CHECK(res.rows[0].sample == 4);
  // Fallback direction: fed position − centre = (0.2, 0, 1) − (1, 0, 1) → −x.
  CHECK(line.now(4)(0) <= centre(0) - r + 1e-7);
  if (res.fallback == mpc::Fallback::None) {
    checkRowReconstruction(line, 0, line.planned(5), sphere(centre, r));
  }
  CHECK(res.command.allFinite());
  CHECK(status != mpc::PlannerStatus::InvalidState);
  INFO("status " << mpc::toString(status));
  CHECK((status == mpc::PlannerStatus::Success ||
         status == mpc::PlannerStatus::RefinementBudgetExhausted));
}

TEST_CASE("obstacles: several obstacles give rows tagged with their index",
          "[obstacles][planner]") {
  StraightLine line;
  line.firstStep();
  const std::vector<mpc::Obstacle<double>> obs{
      sphere(line.planned(3) + Position(0, 0.02, 0), 0.05),
      sphere(line.planned(7) + Position(0, 0, -0.02), 0.05)};
  CHECK(line.secondStep(obs) == mpc::PlannerStatus::Success);
  const auto expected = expectedRows(line, obs);
  REQUIRE(expected == std::vector<std::pair<int, int>>{{0, 2}, {1, 6}});
  checkRowsMatch(line, expected);
  CHECK(line.now(2)(1) == Approx(0.02 - 0.05).margin(1e-7));
  CHECK(line.now(6)(2) == Approx(1.0 - 0.02 + 0.05).margin(1e-7));
  CHECK(line.planner->numObstacles() == 2);
}

TEST_CASE("obstacles: the path bound never exceeds the path's distance, and R keeps the path out",
          "[obstacles][continuous]") {
  std::mt19937 rng(17);
  int inflated_cases = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const double h = plantest::uniform(rng, 0.01, 0.5);
    const double input_limit = plantest::uniform(rng, 0.1, 5.0);
    const Vector3 p = plantest::randomVector(rng, 3, 1.0);
    const Vector3 v = plantest::randomVector(rng, 3, 3.0);
    Vector3 u = plantest::randomVector(rng, 3, 1.0);
    u *= input_limit * plantest::uniform(rng, 0.0, 1.0) / std::max(u.norm(), 1e-12);
    const Vector3 centre = plantest::randomVector(rng, 3, 1.0);
    const Vector3 centre_velocity =
        trial % 2 ? plantest::randomVector(rng, 3, 1.0) : Vector3::Zero();
    // Relative to the moving centre: a(τ) = (p − O) + (v − v_O)τ + ½uτ².
    const auto at = [&](double tau) -> Vector3 {
      return p - centre + (v - centre_velocity) * tau + 0.5 * tau * tau * u;
    };
    double dense = std::numeric_limits<double>::infinity();
    for (int j = 0; j <= 2000; ++j) dense = std::min(dense, at(h * j / 2000.0).norm());
    const Position from = at(0.0);
    const Position to = at(h);
    const double deviation = mpc::chordDeviation(u.norm(), h);
    CAPTURE(trial);
    CHECK(mpc::pathClearanceBound<double>(from, to, deviation) <= dense + 1e-12);
    // The radius r that R = min(‖a‖, ‖b‖) protects with the largest input.
    const double chord = (to - from).norm();
    const double ends = std::min(from.norm(), to.norm());
    const double largest = mpc::chordDeviation(input_limit, h);
    const double r = std::sqrt(std::max(0.0, ends * ends - 0.25 * chord * chord)) - largest;
    if (r > 0.0) {
      ++inflated_cases;
      CHECK(mpc::inflatedRadius(r, largest, chord) == Approx(ends).epsilon(1e-12));
      CHECK(dense >= r - 1e-12);
    }
  }
  CHECK(inflated_cases > 1000);
  // Overflow-safe: far away stays far away; NaN stays NaN.
  const Position far(1e300, 0, 0);
  CHECK(mpc::pathClearanceBound<double>(far, Position(far + Position(0, 1e300, 0)), 0.0) ==
        Approx(1e300));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(std::isnan(mpc::pathClearanceBound<double>(Position(nan, 0, 0), far, 0.0)));
}

TEST_CASE("obstacles: with continuous clearance a row enforces the inflated radius",
          "[obstacles][planner][continuous]") {
  StraightLine line(mpc::ObstacleRowPolicy::EveryCollision, 0.05, true);
  line.firstStep();
  const double r = 0.05;
  const int j = 5;
  const Position centre = line.planned(j) + Position(0, 0.04, 0);
  line.secondStep({sphere(centre, r)});
  const auto& res = line.planner->result();
  REQUIRE(res.num_rows >= 1);
  CHECK(res.rows[0].sample == j - 1);
  // Chords of the straight line: 0.2 m; ū = ‖(1, 1, 1)‖ m/s².
  const double h = line.config.sampling_time;
  const double expected_radius =
      std::sqrt(std::pow(r + std::sqrt(3.0) * h * h / 8.0, 2) + 0.1 * 0.1);
  Position n;
  mpc::tangentNormal<double>(line.planned(j), centre, Position::UnitX(), n);
  const Position free =
      plantest::rollStates(res.smoothing.fed_state, Eigen::VectorXd::Zero(3 * kN), h)
          .col(j - 2)
          .head<3>();
  CHECK(line.planner->lastQp().row_lower(0) ==
        Approx(expected_radius + n.dot(centre - free)).margin(1e-12));
  // The plan's continuous path (from the fed state, densely) keeps r.
  REQUIRE(res.status == mpc::PlannerStatus::Success);
  Vector6 x = res.smoothing.fed_state;
  double dense = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kN; ++i) {
    const Vector3 u = res.planned_inputs.col(i);
    for (int s = 0; s <= 100; ++s) {
      const double tau = h * s / 100.0;
      dense =
          std::min(dense, (x.head<3>() + tau * x.tail<3>() + 0.5 * tau * tau * u - centre).norm());
    }
    x = plantest::integrate<double>(x, u, h);
  }
  CHECK(dense >= r - 1e-9);
  CHECK(res.min_clearance >= -1e-9);
  CHECK(res.min_clearance <= dense - r + 1e-12);  // a lower bound
}
