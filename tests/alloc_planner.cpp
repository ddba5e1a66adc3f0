// No heap allocation on the planner's step path. This file is built into
// mpc_alloc_tests with EIGEN_RUNTIME_NO_MALLOC and assertions on: every
// step() below runs with Eigen's allocator forbidden, so an allocation inside
// it trips eigen_assert and the binary aborts — that abort is the failure.
// Construction, setObstacles() and everything around step() may allocate.
//
// Covered per planner: a whole obstacle-scenario run (rows, refinement
// solves), a soft-row fallback (late collision at speed), the vehicle inside
// a sphere, a NaN state, a NaN reference and a wrong-sized (dynamic)
// reference, and steps after reset(). Planner<20>, Planner<50> (matrices
// heap-backed above Eigen's fixed-size limit) and Planner<20, float>.

#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "alloc_*.cpp must be compiled with EIGEN_RUNTIME_NO_MALLOC (see tests/CMakeLists.txt)"
#endif
#ifdef NDEBUG
#error "alloc_*.cpp needs assertions: Eigen reports a forbidden allocation through eigen_assert"
#endif

#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include "compiled_once.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

namespace {

// Runs one step with allocation forbidden.
template <typename PlannerType, typename Ref>
mpc::PlannerStatus stepWithoutMalloc(PlannerType& planner,
                                     const typename PlannerType::StateVector& x, const Ref& ref) {
  Eigen::internal::set_is_malloc_allowed(false);
  const mpc::PlannerStatus status = planner.step(x, ref);
  Eigen::internal::set_is_malloc_allowed(true);
  return status;
}

struct Coverage {
  int steps = 0;
  int rows = 0;         // steps with obstacle rows
  int refinements = 0;  // steps with more than one QP solve and no fallback
  int soft = 0;         // soft-row fallbacks
  int inside = 0;
  int invalid_state = 0;
  int invalid_reference = 0;
};

template <int N, typename Scalar>
Coverage runPlanner() {
  using PlannerType = mpc::Planner<N, Scalar>;
  using State = typename PlannerType::StateVector;
  using Vec3 = Eigen::Matrix<Scalar, 3, 1>;
  const Scalar h = Scalar(0.2);

  mpc::PlannerConfig<Scalar> config;
  auto planner = std::make_unique<PlannerType>(config);
  REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
  mpc::Obstacle<Scalar> paper;
  paper.centre = Vec3(0, 0, Scalar(0.75));
  paper.radius = Scalar(0.25);
  std::vector<mpc::Obstacle<Scalar>> obstacles{paper};
  REQUIRE(planner->setObstacles(obstacles) == mpc::PlannerSetupStatus::Success);

  Coverage c;
  const auto tally = [&](mpc::PlannerStatus s) {
    const auto& r = planner->result();
    ++c.steps;
    if (r.num_rows > 0) ++c.rows;
    if (r.qp_solves > 1 && r.fallback == mpc::Fallback::None) ++c.refinements;
    if (r.fallback == mpc::Fallback::SoftRows) ++c.soft;
    if (s == mpc::PlannerStatus::InsideObstacle) ++c.inside;
    if (s == mpc::PlannerStatus::InvalidState) ++c.invalid_state;
    if (s == mpc::PlannerStatus::InvalidReference) ++c.invalid_reference;
    REQUIRE(r.command.allFinite());
  };

  // Preallocated fixed-size reference; the lemniscate of the obstacle scenario.
  Eigen::Matrix<Scalar, 3, N> ref;
  const mpc::Lemniscate<Scalar> lemniscate;
  State x;
  x << 0, 0, Scalar(0.2), 0, 0, 0;
  for (int k = 0; k < 100; ++k) {
    mpc::sampleHorizon(lemniscate, Scalar(k) * h, h, ref);
    if (k == 40) {
      State bad = x;
      bad(1) = std::numeric_limits<Scalar>::quiet_NaN();
      tally(stepWithoutMalloc(*planner, bad, ref));  // InvalidState
    }
    if (k == 41) {
      Eigen::Matrix<Scalar, 3, N> bad_ref = ref;
      bad_ref(2, N / 2) = std::numeric_limits<Scalar>::infinity();
      tally(stepWithoutMalloc(*planner, x, bad_ref));  // InvalidReference
    }
    tally(stepWithoutMalloc(*planner, x, ref));
    x = mpc::stepModel<Scalar>(x, planner->result().command, h);
  }

  // A wrong-sized dynamic reference (allocated here, outside the bracket).
  const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> wrong =
      Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>::Zero(3, N + 1);
  tally(stepWithoutMalloc(*planner, x, wrong));

  // Refinement on the first step after reset(): at rest, the unforced
  // prediction stays put (no rows), but the plan towards a goal behind a
  // sphere cuts through it; rows are added for the intruding samples.
  planner->reset();
  mpc::Obstacle<Scalar> between;
  between.centre = Vec3(Scalar(0.6), Scalar(0.02), Scalar(1));
  between.radius = Scalar(0.2);
  obstacles.assign(1, between);
  REQUIRE(planner->setObstacles(obstacles) == mpc::PlannerSetupStatus::Success);
  x << 0, 0, 1, 0, 0, 0;
  for (int j = 0; j < N; ++j) ref.col(j) = Vec3(Scalar(1.5), 0, 1);
  for (int k = 0; k < 10; ++k) {
    tally(stepWithoutMalloc(*planner, x, ref));
    x = mpc::stepModel<Scalar>(x, planner->result().command, h);
  }

  // Soft rows: 3 m/s straight at a sphere whose surface is 0.15 m ahead.
  planner->reset();
  mpc::Obstacle<Scalar> wall;
  wall.centre = Vec3(Scalar(0.65), 0, 1);
  wall.radius = Scalar(0.25);
  obstacles.assign(1, wall);
  REQUIRE(planner->setObstacles(obstacles) == mpc::PlannerSetupStatus::Success);
  x << 0, 0, 1, 3, 0, 0;
  for (int j = 0; j < N; ++j) ref.col(j) = Vec3(Scalar(3) * h * Scalar(j + 1), 0, 1);
  for (int k = 0; k < 3; ++k) {
    tally(stepWithoutMalloc(*planner, x, ref));
    x = mpc::stepModel<Scalar>(x, planner->result().command, h);
  }

  // Inside a sphere.
  planner->reset();
  obstacles.assign(1, paper);
  REQUIRE(planner->setObstacles(obstacles) == mpc::PlannerSetupStatus::Success);
  x << Scalar(0.05), 0, Scalar(0.75), 0, 0, 0;
  mpc::sampleHorizon(lemniscate, Scalar(0), h, ref);
  tally(stepWithoutMalloc(*planner, x, ref));
  return c;
}

template <int N, typename Scalar>
void checkPlanner(const char* name) {
  const Coverage c = runPlanner<N, Scalar>();
  WARN(name << ": " << c.steps << " steps without allocation; rows on " << c.rows
            << ", refinement solves on " << c.refinements << ", soft fallbacks " << c.soft
            << ", inside " << c.inside << ", invalid state " << c.invalid_state
            << ", invalid reference " << c.invalid_reference);
  // The run exercised every path it claims to.
  CHECK(c.rows > 0);
  CHECK(c.refinements > 0);
  CHECK(c.soft > 0);
  CHECK(c.inside >= 1);
  CHECK(c.invalid_state == 1);
  CHECK(c.invalid_reference == 2);
}

}  // namespace

TEST_CASE("alloc: the bracket really forbids Eigen allocations", "[alloc]") {
  Eigen::internal::set_is_malloc_allowed(false);
  const bool allowed = Eigen::internal::is_malloc_allowed();
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK_FALSE(allowed);
  CHECK(Eigen::internal::is_malloc_allowed());
}

TEST_CASE("alloc: Planner<20> steps allocate nothing", "[alloc][planner]") {
  checkPlanner<20, double>("Planner<20>");
}

TEST_CASE("alloc: Planner<50> (heap-backed matrices) steps allocate nothing", "[alloc][planner]") {
  // 3N×3N doubles = 180 kB, above EIGEN_STACK_ALLOCATION_LIMIT: dynamic storage
  // sized once at construction.
  static_assert(!mpc::detail::fitsFixed(150, 150, sizeof(double)), "expected heap-backed H");
  checkPlanner<50, double>("Planner<50>");
}

TEST_CASE("alloc: Planner<20, float> steps allocate nothing", "[alloc][planner][float]") {
  checkPlanner<20, float>("Planner<20, float>");
}
