// The planner's whole footprint: sizeof plus every byte it allocates while
// it is built and while it steps, counted by replacing the global operator
// new of this test binary. The README's memory table quotes these limits.

#include <mpc/planner.hpp>
#include <mpc/trajectory.hpp>

#include "compiled_once.hpp"

#include <catch2/catch.hpp>

#include <cstddef>
#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

namespace {
std::size_t g_allocated = 0;  // bytes asked of operator new since the last reset
int g_allocations = 0;
}  // namespace

void* operator new(std::size_t bytes) {
  g_allocated += bytes;
  ++g_allocations;
  if (void* p = std::malloc(bytes ? bytes : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t bytes) { return operator new(bytes); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace {

struct Footprint {
  std::size_t object = 0;
  std::size_t construction_heap = 0;
  int step_allocations = 0;
};

// Builds the planner on the heap (its own bytes are sizeof, not counted as
// heap), then runs the paper's obstacle scenario for 40 steps.
template <int N, typename Scalar>
Footprint measure() {
  using PlannerType = mpc::Planner<N, Scalar>;
  Footprint f;
  f.object = sizeof(PlannerType);
  constexpr std::size_t align = alignof(PlannerType);
  void* storage = std::aligned_alloc(align, (sizeof(PlannerType) + align - 1) / align * align);
  REQUIRE(storage != nullptr);
  g_allocated = 0;
  PlannerType* planner = new (storage) PlannerType();
  f.construction_heap = g_allocated;
  REQUIRE(planner->setupStatus() == mpc::PlannerSetupStatus::Success);
  mpc::Obstacle<Scalar> sphere;
  sphere.centre << Scalar(0), Scalar(0), Scalar(0.75);
  sphere.radius = Scalar(0.25);
  const std::array<mpc::Obstacle<Scalar>, 1> obstacles{sphere};
  REQUIRE(planner->setObstacles(obstacles) == mpc::PlannerSetupStatus::Success);
  typename PlannerType::StateVector x;
  x << Scalar(0), Scalar(0), Scalar(0.2), Scalar(0), Scalar(0), Scalar(0);
  Eigen::Matrix<Scalar, 3, N> reference;
  const mpc::Lemniscate<Scalar> path;
  g_allocations = 0;
  int rows = 0;
  for (int k = 0; k < 40; ++k) {
    mpc::sampleHorizon(path, Scalar(0.2) * Scalar(k), Scalar(0.2), reference);
    planner->step(x, reference);
    rows += planner->result().num_rows;
    x = mpc::stepModel<Scalar>(x, planner->result().command, Scalar(0.2));
  }
  f.step_allocations = g_allocations;
  CHECK(rows > 0);  // the run met the sphere
  planner->~PlannerType();
  std::free(storage);
  return f;
}

}  // namespace

TEST_CASE("memory: the planner fits a flight controller, with no heap", "[memory][planner]") {
  const Footprint f10 = measure<10, float>();
  const Footprint f20 = measure<20, float>();
  const Footprint d20 = measure<20, double>();
  for (const Footprint& f : {f10, f20, d20}) {
    CAPTURE(f.object, f.construction_heap);
    CHECK(f.construction_heap == 0);
    CHECK(f.step_allocations == 0);
  }
  CHECK(f10.object + f10.construction_heap <= 20 * 1024);
  CHECK(f20.object + f20.construction_heap <= 64 * 1024);
  CHECK(d20.object + d20.construction_heap <= 128 * 1024);
}

TEST_CASE("memory: full weight matrices allocate at setWeightMatrices, never in a step",
          "[memory][planner]") {
  constexpr int n = 3 * 10;
  auto planner = std::make_unique<mpc::Planner<10>>();
  Eigen::MatrixXd q = Eigen::MatrixXd::Identity(n, n), r = 0.04 * q, s = 0.005 * q;
  for (int i = 0; i + 1 < n; ++i) q(i, i + 1) = q(i + 1, i) = 0.2;  // couples the axes
  g_allocated = 0;
  REQUIRE(planner->setWeightMatrices(q, r, s) == mpc::PlannerSetupStatus::Success);
  CHECK(g_allocated > 0);
  mpc::State<double> x = mpc::State<double>::Zero();
  const Eigen::Matrix<double, 3, 10> reference = Eigen::Matrix<double, 3, 10>::Constant(0.5);
  g_allocations = 0;
  for (int k = 0; k < 5; ++k) {
    REQUIRE(mpc::succeeded(planner->step(x, reference)));
    x = mpc::stepModel<double>(x, planner->result().command, 0.2);
  }
  CHECK(g_allocations == 0);
}
