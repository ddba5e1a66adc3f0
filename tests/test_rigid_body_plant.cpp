// Tests of the simulated rigid-body quadrotor (src/rigid_body_plant.hpp): closed-form checks of
// the RK4 integration, first-order attitude/thrust response, drag, and NaN handling, plus the
// map -> plant round trip the closed-loop scenarios rely on.
#include "rigid_body_plant.hpp"

#include <mpc/attitude_thrust_map.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

namespace {

using mpc::sim::PlantStatus;
using mpc::sim::RigidBodyPlant;
using mpc::sim::RigidBodyPlantSettings;

constexpr double kPi = 3.14159265358979323846;

/// Instantaneous attitude and thrust, no drag: the plant is then a pure double integrator of the
/// force-model acceleration.
RigidBodyPlantSettings idealSettings() {
  RigidBodyPlantSettings s;
  s.mass = 1.3;
  s.attitude_time_constant = 0.0;
  s.thrust_time_constant = 0.0;
  return s;
}

mpc::AttitudeThrustMapSettings<double> mapSettings(const RigidBodyPlantSettings& p) {
  mpc::AttitudeThrustMapSettings<double> s;
  s.mass = p.mass;
  s.gravity = p.gravity;
  s.max_thrust = 4.0 * p.mass * p.gravity;
  return s;
}

/// Three draws in a fixed order (constructor arguments would be evaluated in unspecified order).
Eigen::Vector3d draw3(std::uniform_real_distribution<double>& d, std::mt19937& rng) {
  Eigen::Vector3d v;
  v << d(rng), d(rng), d(rng);
  return v;
}

bool finiteState(const RigidBodyPlant& plant) {
  const auto a = plant.attitude();
  return plant.state().allFinite() && std::isfinite(a.roll) && std::isfinite(a.pitch) &&
         std::isfinite(a.yaw) && std::isfinite(a.thrust);
}

}  // namespace

TEST_CASE("plant settings and reset", "[plant]") {
  SECTION("defaults") {
    const RigidBodyPlant plant;
    REQUIRE(plant.status() == PlantStatus::Success);
    CHECK(plant.substeps() == 40);  // 0.2 s / 0.005 s
    CHECK(plant.position().isZero());
    CHECK(plant.attitude().thrust == Approx(9.81));
    CHECK(std::string(mpc::sim::toString(PlantStatus::InvalidInput)).size() > 3);
  }
  SECTION("a step that does not divide the period is shortened") {
    RigidBodyPlantSettings s;
    s.integration_step = 0.003;
    const RigidBodyPlant plant(s);
    CHECK(plant.substeps() == 67);  // ceil(0.2 / 0.003)
  }
  SECTION("invalid settings: the plant refuses to move") {
    RigidBodyPlantSettings s;
    const int which = GENERATE(range(0, 5));
    CAPTURE(which);
    if (which == 0) s.mass = 0.0;
    if (which == 1) s.attitude_time_constant = -0.1;
    if (which == 2) s.drag = Eigen::Vector3d(0.1, std::nan(""), 0.0);
    if (which == 3) s.integration_step = 0.0;
    if (which == 4) s.control_period = -1.0;
    CHECK(mpc::sim::validate(s) == PlantStatus::InvalidSettings);
    RigidBodyPlant plant(s);
    REQUIRE(plant.status() == PlantStatus::InvalidSettings);
    plant.reset(Eigen::Vector3d(1, 2, 3), Eigen::Vector3d::Zero());
    CHECK(plant.step(mpc::AttitudeCommand<double>{}) == PlantStatus::InvalidSettings);
    CHECK(plant.position() == Eigen::Vector3d(1, 2, 3));
    CHECK(finiteState(plant));
  }
  SECTION("reset levels the vehicle and restarts time") {
    RigidBodyPlant plant;
    mpc::AttitudeCommand<double> cmd;
    cmd.roll = 0.2;
    cmd.thrust = 12.0;
    plant.step(cmd);
    REQUIRE(plant.attitude().roll != 0.0);
    CHECK(plant.reset(Eigen::Vector3d(0, 0, 0.2), Eigen::Vector3d(0.1, 0, 0), 0.5) ==
          PlantStatus::Success);
    CHECK(plant.time() == 0.0);
    CHECK(plant.attitude().roll == 0.0);
    CHECK(plant.attitude().pitch == 0.0);
    CHECK(plant.attitude().yaw == 0.5);
    CHECK(plant.state() == (Eigen::Matrix<double, 6, 1>() << 0, 0, 0.2, 0.1, 0, 0).finished());
    CHECK(plant.reset(Eigen::Vector3d(std::nan(""), 0, 0), Eigen::Vector3d::Zero()) ==
          PlantStatus::InvalidInput);
    CHECK(finiteState(plant));
  }
}

TEST_CASE("plant: constant acceleration is integrated exactly", "[plant]") {
  const unsigned seed = GENERATE(1u, 5u, 12u);
  CAPTURE(seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0), yaw(-kPi, kPi);
  const auto ps = idealSettings();
  const mpc::AttitudeThrustMap<double> map(mapSettings(ps));
  RigidBodyPlant plant(ps);
  const Eigen::Vector3d p0 = draw3(u, rng);
  const Eigen::Vector3d v0 = draw3(u, rng);
  plant.reset(p0, v0);
  const Eigen::Vector3d a = draw3(u, rng);
  const Eigen::Vector3d d = 0.1 * draw3(u, rng);  // disturbance
  mpc::AttitudeCommand<double> cmd;
  REQUIRE(map.exact(a, cmd, yaw(rng)) == mpc::AttitudeMapStatus::Success);
  CAPTURE(a.transpose(), d.transpose());
  REQUIRE(plant.step(cmd, d) == PlantStatus::Success);
  const double h = ps.control_period;
  // expected: p0 + v0 h + (a + d) h^2 / 2 and v0 + (a + d) h to 1e-9, because with instantaneous
  // attitude the acceleration is constant and RK4 integrates polynomials of degree <= 4 exactly;
  // the map -> plant chain reproduces a because both use the same force model.
  CHECK((plant.position() - (p0 + v0 * h + 0.5 * (a + d) * h * h)).norm() < 1e-9);
  CHECK((plant.velocity() - (v0 + (a + d) * h)).norm() < 1e-9);
  CHECK(plant.time() == Approx(h));
  CHECK(plant.attitude().roll == cmd.roll);
  CHECK(plant.attitude().thrust == cmd.thrust);
}

TEST_CASE("plant: first-order attitude and thrust response", "[plant]") {
  RigidBodyPlantSettings s;
  s.attitude_time_constant = 0.1;
  s.thrust_time_constant = 0.05;
  RigidBodyPlant plant(s);
  mpc::AttitudeCommand<double> cmd;
  cmd.roll = 0.2;
  cmd.pitch = -0.15;
  cmd.yaw = 0.4;
  cmd.thrust = 12.0;
  const double hover = s.mass * s.gravity;
  REQUIRE(plant.step(cmd) == PlantStatus::Success);
  const double h = s.control_period;
  // expected: x(h) = x_cmd + (x0 - x_cmd) exp(-h / tau), the solution of x' = (x_cmd - x) / tau;
  // RK4 with h/tau = 0.05 per step is accurate to about 1e-9 relative here.
  const double decay = std::exp(-h / s.attitude_time_constant);
  CHECK(plant.attitude().roll == Approx(0.2 * (1 - decay)).margin(1e-8));
  CHECK(plant.attitude().pitch == Approx(-0.15 * (1 - decay)).margin(1e-8));
  CHECK(plant.attitude().yaw == Approx(0.4 * (1 - decay)).margin(1e-8));
  const double thrust_decay = std::exp(-h / s.thrust_time_constant);
  CHECK(plant.attitude().thrust == Approx(12.0 + (hover - 12.0) * thrust_decay).margin(1e-7));
  // second period continues the same exponential
  REQUIRE(plant.step(cmd) == PlantStatus::Success);
  CHECK(plant.attitude().roll == Approx(0.2 * (1 - decay * decay)).margin(1e-8));

  SECTION("yaw turns the short way across +-pi") {
    plant.reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 3.0);
    mpc::AttitudeCommand<double> turn;
    turn.yaw = -3.0;  // 2 pi - 6 = 0.283 rad away through pi, 6 rad the long way
    turn.thrust = hover;
    REQUIRE(plant.step(turn) == PlantStatus::Success);
    // expected: |yaw| stays near pi, because the wrapped error is 0.283 rad through +-pi.
    CHECK(std::abs(plant.attitude().yaw) > 3.0);
    for (int i = 0; i < 20; ++i) plant.step(turn);
    CHECK(plant.attitude().yaw == Approx(-3.0).margin(1e-6));
  }
}

TEST_CASE("plant: linear drag gives terminal velocity a / k", "[plant]") {
  RigidBodyPlantSettings s;
  s.attitude_time_constant = 0.1;
  // z needs drag too: while the attitude lags, the tilted-thrust command over-lifts briefly and
  // without drag that vertical velocity would never decay.
  s.drag = Eigen::Vector3d(0.5, 0.8, 0.3);
  const mpc::AttitudeThrustMap<double> map(mapSettings(s));
  RigidBodyPlant plant(s);
  const Eigen::Vector3d a(1.0, -0.6, 0.0);
  mpc::AttitudeCommand<double> cmd;
  REQUIRE(map.exact(a, cmd) == mpc::AttitudeMapStatus::Success);
  for (int i = 0; i < 250; ++i) {  // 50 s = 25 drag time constants
    REQUIRE(plant.step(cmd) == PlantStatus::Success);
  }
  // expected: v_i = a_i / k_i, because at terminal velocity thrust acceleration balances drag.
  CHECK(plant.velocity().x() == Approx(1.0 / 0.5).epsilon(1e-6));
  CHECK(plant.velocity().y() == Approx(-0.6 / 0.8).epsilon(1e-6));
  CHECK(plant.velocity().z() == Approx(0.0).margin(1e-6));
}

TEST_CASE("plant: NaN input holds the previous command", "[plant]") {
  const auto ps = idealSettings();
  const mpc::AttitudeThrustMap<double> map(mapSettings(ps));
  RigidBodyPlant plant(ps), twin(ps);
  mpc::AttitudeCommand<double> cmd;
  REQUIRE(map.exact(Eigen::Vector3d(0.5, 0.2, -0.1), cmd) == mpc::AttitudeMapStatus::Success);
  plant.step(cmd);
  twin.step(cmd);
  mpc::AttitudeCommand<double> bad = cmd;
  const int which = GENERATE(range(0, 4));
  CAPTURE(which);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (which == 0) bad.roll = nan;
  if (which == 1) bad.pitch = std::numeric_limits<double>::infinity();
  if (which == 2) bad.yaw = nan;
  if (which == 3) bad.thrust = nan;
  // expected: InvalidInput and exactly the motion of the previous command, because the plant
  // holds the last valid command rather than propagating a NaN.
  CHECK(plant.step(bad) == PlantStatus::InvalidInput);
  twin.step(cmd);
  CHECK(finiteState(plant));
  CHECK(plant.state() == twin.state());
  CHECK(plant.heldCommand().thrust == cmd.thrust);

  SECTION("NaN disturbance is ignored") {
    CHECK(plant.step(cmd, Eigen::Vector3d(nan, 0, 0)) == PlantStatus::InvalidInput);
    twin.step(cmd);
    CHECK(plant.state() == twin.state());
  }
  SECTION("a finite command that overflows keeps the last finite state") {
    mpc::AttitudeCommand<double> huge = cmd;
    huge.thrust = 1.7e308;
    const auto before = plant.state();
    CHECK(plant.step(huge) == PlantStatus::InvalidInput);
    CHECK(finiteState(plant));
    CHECK(plant.state() == before);
  }
}

TEST_CASE("plant: hover at rest stays put", "[plant]") {
  RigidBodyPlant plant;  // default time constants
  plant.reset(Eigen::Vector3d(0, 0, 0.2), Eigen::Vector3d::Zero());
  const mpc::AttitudeThrustMap<double> map;
  mpc::AttitudeCommand<double> cmd;
  REQUIRE(map.exact(Eigen::Vector3d::Zero(), cmd) == mpc::AttitudeMapStatus::Success);
  for (int i = 0; i < 100; ++i) plant.step(cmd);
  // expected: no drift, because level thrust m g balances gravity exactly.
  CHECK((plant.position() - Eigen::Vector3d(0, 0, 0.2)).norm() < 1e-12);
  CHECK(plant.time() == Approx(20.0));
}
