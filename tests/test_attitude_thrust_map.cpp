// Tests of <mpc/attitude_thrust_map.hpp>: the exact rigid-body map, the paper's affine map
// (eq. 22-23), its calibration, and the NED/FRD conversion. Case list after PX4's
// ControlMathTest: hover, tiny tilt, random; thrust down, zero thrust, NaN.
#include <mpc/attitude_calibration.hpp>
#include <mpc/attitude_thrust_map.hpp>
#include <mpc/ned_frd_setpoint.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

namespace {

using mpc::AttitudeMapStatus;

constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9.81;

/// Round-trip tolerance on accelerations (m/s^2) for each precision.
template <typename Scalar>
double accelerationTolerance() {
  return std::is_same<Scalar, float>::value ? 1e-4 : 1e-9;
}

/// Settings used by most tests: a 1.3 kg vehicle, limits wide enough for the random box below.
template <typename Scalar = double>
mpc::AttitudeThrustMapSettings<Scalar> testSettings() {
  mpc::AttitudeThrustMapSettings<Scalar> s;
  s.mass = Scalar(1.3);
  s.gravity = Scalar(kG);
  s.max_tilt = Scalar(35.0 * kPi / 180.0);
  s.min_thrust = Scalar(1.0);
  s.max_thrust = Scalar(30.0);
  s.hover_thrust_normalised = Scalar(0.4);
  return s;
}

// Independently written elementary rotations (not the library's helpers).
Eigen::Matrix3d rotX(double a) {
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return r;
}
Eigen::Matrix3d rotY(double a) {
  Eigen::Matrix3d r;
  r << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return r;
}
Eigen::Matrix3d rotZ(double a) {
  Eigen::Matrix3d r;
  r << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return r;
}

/// Thrust force direction of a command, from the independent rotations: R e_z.
Eigen::Vector3d bodyZ(double roll, double pitch, double yaw) {
  return rotZ(yaw) * rotY(pitch) * rotX(roll) * Eigen::Vector3d::UnitZ();
}

/// Three draws in a fixed order (constructor arguments are evaluated in an unspecified order,
/// which would make a seed give different samples on different compilers).
template <typename Distribution>
Eigen::Vector3d draw3(Distribution& d, std::mt19937& rng) {
  Eigen::Vector3d v;
  v << d(rng), d(rng), d(rng);  // operator<< and operator, are sequenced left to right
  return v;
}

/// Every numeric field finite.
template <typename Scalar>
bool allFinite(const mpc::AttitudeCommand<Scalar>& c) {
  return std::isfinite(c.roll) && std::isfinite(c.pitch) && std::isfinite(c.yaw) &&
         std::isfinite(c.thrust) && std::isfinite(c.thrust_normalised) &&
         c.attitude.coeffs().allFinite();
}

/// Angle between body z and world z.
template <typename Scalar>
double tilt(const mpc::AttitudeCommand<Scalar>& c) {
  return std::acos(std::min(1.0, static_cast<double>(std::cos(c.roll) * std::cos(c.pitch))));
}

}  // namespace

TEST_CASE("status helpers", "[attitude_map]") {
  // expected: every status has a message and only Success/Limited count as success, because
  // callers branch on succeeded() and log toString().
  for (const auto s : {AttitudeMapStatus::Success, AttitudeMapStatus::Limited,
                       AttitudeMapStatus::NotRun, AttitudeMapStatus::InvalidInput,
                       AttitudeMapStatus::InvalidSettings, AttitudeMapStatus::InvalidCoefficients,
                       AttitudeMapStatus::BelowFreeFall, AttitudeMapStatus::TooFewSamples,
                       AttitudeMapStatus::DegenerateSamples, AttitudeMapStatus::NotMonotone}) {
    CAPTURE(static_cast<int>(s));
    REQUIRE(mpc::toString(s) != nullptr);
    CHECK(std::string(mpc::toString(s)).size() > 3);
    CHECK(mpc::succeeded(s) ==
          (s == AttitudeMapStatus::Success || s == AttitudeMapStatus::Limited));
  }
}

TEST_CASE("settings validation", "[attitude_map]") {
  SECTION("defaults are valid") {
    CHECK(mpc::validate(mpc::AttitudeThrustMapSettings<double>{}) == AttitudeMapStatus::Success);
    CHECK(mpc::validate(mpc::AttitudeThrustMapSettings<float>{}) == AttitudeMapStatus::Success);
    CHECK(mpc::AttitudeThrustMap<double>{}.setupStatus() == AttitudeMapStatus::Success);
  }
  SECTION("bad settings are rejected and every call falls back to finite output") {
    auto s = testSettings();
    const int which = GENERATE(range(0, 9));
    CAPTURE(which);
    switch (which) {
      case 0: s.mass = 0.0; break;
      case 1: s.mass = -1.0; break;
      case 2: s.mass = std::numeric_limits<double>::quiet_NaN(); break;
      case 3: s.max_tilt = kPi / 2; break;
      case 4: s.min_thrust = 40.0; break;  // above max
      case 5: s.max_thrust = 10.0; break;  // below hover m g = 12.75 N
      case 6: s.hover_thrust_normalised = 0.0; break;
      case 7: s.gravity = -9.81; break;
      default: s.max_thrust = std::numeric_limits<double>::infinity(); break;
    }
    CHECK(mpc::validate(s) == AttitudeMapStatus::InvalidSettings);
    const mpc::AttitudeThrustMap<double> map(s);
    REQUIRE(map.setupStatus() == AttitudeMapStatus::InvalidSettings);
    mpc::AttitudeCommand<double> out;
    // expected: level attitude and a finite hover guess, because nothing better is known.
    CHECK(map.exact(Eigen::Vector3d(1, 2, 3), out) == AttitudeMapStatus::InvalidSettings);
    CHECK(allFinite(out));
    CHECK(out.roll == 0.0);
    CHECK(out.pitch == 0.0);
    CHECK(out.limited);
    CHECK(map.affine(Eigen::Vector3d(1, 2, 3), map.smallAngleCoefficients(), out) ==
          AttitudeMapStatus::InvalidSettings);
    CHECK(allFinite(out));
    Eigen::Vector3d a;
    CHECK(map.acceleration(out, a) == AttitudeMapStatus::InvalidSettings);
    CHECK(a.allFinite());
    mpc::NedFrdSetpoint<double> ned;
    CHECK(mpc::toNedFrd(map, out, ned) == AttitudeMapStatus::InvalidSettings);
    CHECK(ned.attitude.coeffs().allFinite());
    CHECK(std::isfinite(ned.thrust_body_z));
  }
}

TEMPLATE_TEST_CASE("exact map: hover", "[attitude_map]", float, double) {
  using Vec = Eigen::Matrix<TestType, 3, 1>;
  const auto s = testSettings<TestType>();
  const mpc::AttitudeThrustMap<TestType> map(s);
  mpc::AttitudeCommand<TestType> out;
  // expected: identity attitude and T = m g, because zero acceleration needs thrust straight up
  // balancing gravity; normalised thrust equals the hover parameter by definition.
  REQUIRE(map.exact(Vec::Zero(), out) == AttitudeMapStatus::Success);
  CHECK(out.roll == TestType(0));
  CHECK(out.pitch == TestType(0));
  CHECK(out.yaw == TestType(0));
  CHECK(out.thrust == Approx(s.mass * s.gravity).epsilon(1e-6));
  CHECK(out.thrust_normalised == Approx(s.hover_thrust_normalised).epsilon(1e-6));
  CHECK(out.attitude.angularDistance(Eigen::Quaternion<TestType>::Identity()) ==
        Approx(0).margin(1e-6));
  CHECK_FALSE(out.limited);
}

TEST_CASE("exact map: signs of pure x and pure y accelerations", "[attitude_map]") {
  const auto s = testSettings();
  const mpc::AttitudeThrustMap<double> map(s);
  mpc::AttitudeCommand<double> out;

  SECTION("+x acceleration") {
    REQUIRE(map.exact(Eigen::Vector3d(2.0, 0, 0), out) == AttitudeMapStatus::Success);
    // expected: pitch = atan(a_x / g) > 0 and no roll, because positive pitch tilts the thrust
    // toward +x and level flight needs the vertical component to stay m g.
    CHECK(out.pitch > 0.0);
    CHECK(out.pitch == Approx(std::atan(2.0 / kG)).epsilon(1e-12));
    CHECK(out.roll == 0.0);
    CHECK(out.thrust == Approx(s.mass * std::hypot(2.0, kG)).epsilon(1e-12));
    // a_x = g tan(theta) for level-altitude flight, as the header promises.
    CHECK(kG * std::tan(out.pitch) == Approx(2.0).epsilon(1e-12));
  }
  SECTION("-x acceleration") {
    REQUIRE(map.exact(Eigen::Vector3d(-2.0, 0, 0), out) == AttitudeMapStatus::Success);
    CHECK(out.pitch == Approx(-std::atan(2.0 / kG)).epsilon(1e-12));  // mirror image
    CHECK(out.roll == 0.0);
  }
  SECTION("+y acceleration") {
    REQUIRE(map.exact(Eigen::Vector3d(0, 2.0, 0), out) == AttitudeMapStatus::Success);
    // expected: roll = -atan(a_y / g) < 0 and no pitch, because rotating body z about +x by a
    // positive angle points it toward -y (right-hand rule).
    CHECK(out.roll < 0.0);
    CHECK(out.roll == Approx(-std::atan(2.0 / kG)).epsilon(1e-12));
    CHECK(out.pitch == 0.0);
  }
  SECTION("direction agrees with independently written rotations") {
    REQUIRE(map.exact(Eigen::Vector3d(1.0, -1.5, 0.5), out) == AttitudeMapStatus::Success);
    const Eigen::Vector3d expected = Eigen::Vector3d(1.0, -1.5, 0.5 + kG).normalized();
    CHECK((bodyZ(out.roll, out.pitch, out.yaw) - expected).norm() < 1e-12);
    // the quaternion is the same rotation as the Euler angles
    const Eigen::Matrix3d r = rotZ(out.yaw) * rotY(out.pitch) * rotX(out.roll);
    CHECK((out.attitude.toRotationMatrix() - r).norm() < 1e-12);
  }
}

TEMPLATE_TEST_CASE("exact map: random round trip through the rigid-body model", "[attitude_map]",
                   float, double) {
  using Vec = Eigen::Matrix<TestType, 3, 1>;
  const unsigned seed = GENERATE(1u, 7u, 42u, 2024u);
  CAPTURE(seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> horizontal(-3.0, 3.0), vertical(-3.0, 3.0), yaw(-4.0, 4.0);
  const auto s = testSettings<TestType>();
  const mpc::AttitudeThrustMap<TestType> map(s);
  for (int i = 0; i < 50; ++i) {
    // Inside the limits: |a_h| <= 4.3 < (g - 3) tan(35 deg) = 4.77 and m |a + g e_z| < 30 N.
    Vec a;
    a << TestType(horizontal(rng)), TestType(horizontal(rng)), TestType(vertical(rng));
    const TestType psi = TestType(yaw(rng));
    CAPTURE(i, a.transpose(), psi);
    mpc::AttitudeCommand<TestType> out;
    REQUIRE(map.exact(a, out, psi) == AttitudeMapStatus::Success);
    CHECK_FALSE(out.limited);
    Vec back;
    REQUIRE(map.acceleration(out, back) == AttitudeMapStatus::Success);
    // expected: the same acceleration, because acceleration() is the force model exact() inverts.
    CHECK((back - a).norm() < accelerationTolerance<TestType>());
    CHECK(std::abs(out.yaw - mpc::detail::wrapAngle(psi)) < 1e-5);
    CHECK(std::abs(static_cast<double>(out.thrust) -
                   s.mass * (a.template cast<double>() + kG * Eigen::Vector3d::UnitZ()).norm()) <
          1e-4);
    // the quaternion field matches the Euler angles (independent rotation matrices)
    const Eigen::Matrix3d r =
        rotZ(double(out.yaw)) * rotY(double(out.pitch)) * rotX(double(out.roll));
    CHECK((out.attitude.toRotationMatrix().template cast<double>() - r).norm() < 1e-5);
  }
}

TEST_CASE("exact map: a yaw change affects only yaw", "[attitude_map]") {
  const unsigned seed = GENERATE(3u, 11u, 99u);
  CAPTURE(seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0), yaw(-kPi, kPi);
  const mpc::AttitudeThrustMap<double> map(testSettings());
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d heading = draw3(u, rng);  // acceleration in the heading frame
    const double psi = yaw(rng);
    CAPTURE(heading.transpose(), psi);
    const Eigen::Vector3d world = rotZ(psi) * heading;
    mpc::AttitudeCommand<double> at_zero, yawed;
    REQUIRE(map.exact(heading, at_zero, 0.0) == AttitudeMapStatus::Success);
    REQUIRE(map.exact(world, yawed, psi) == AttitudeMapStatus::Success);
    // expected: identical roll, pitch and thrust, because they are defined in the heading frame.
    CHECK(yawed.roll == Approx(at_zero.roll).margin(1e-12));
    CHECK(yawed.pitch == Approx(at_zero.pitch).margin(1e-12));
    CHECK(yawed.thrust == Approx(at_zero.thrust).epsilon(1e-12));
    CHECK(yawed.yaw == Approx(psi).margin(1e-12));
    // expected: q(psi) = q_z(psi) q(0), because R = Rz(psi) Ry Rx.
    const Eigen::Quaterniond qz(Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()));
    CHECK(yawed.attitude.angularDistance(qz * at_zero.attitude) < 1e-12);
    Eigen::Vector3d back;
    REQUIRE(map.acceleration(yawed, back) == AttitudeMapStatus::Success);
    CHECK((back - world).norm() < 1e-9);
  }
}

TEST_CASE("exact map: near-identity and zero-horizontal inputs", "[attitude_map]") {
  const auto s = testSettings();
  const mpc::AttitudeThrustMap<double> map(s);
  mpc::AttitudeCommand<double> out;
  SECTION("tilt of 1e-8 rad") {
    const double theta = 1e-8;
    REQUIRE(map.exact(Eigen::Vector3d(kG * std::tan(theta), 0, 0), out) ==
            AttitudeMapStatus::Success);
    // expected: pitch 1e-8 to full relative precision, because atan2 has no cancellation here.
    CHECK(out.pitch == Approx(theta).epsilon(1e-9));
    CHECK(out.roll == 0.0);
    REQUIRE(map.exact(Eigen::Vector3d(0, -kG * std::tan(theta), 0), out) ==
            AttitudeMapStatus::Success);
    CHECK(out.roll == Approx(theta).epsilon(1e-9));  // -y acceleration -> positive roll
    CHECK(out.pitch == 0.0);
  }
  SECTION("vertical only") {
    for (const double az : {-9.0, -1.0, 0.0, 1.0, 5.0}) {
      CAPTURE(az);
      REQUIRE(succeeded(map.exact(Eigen::Vector3d(0, 0, az), out, 0.3)));
      // expected: exactly level, because the horizontal part is exactly zero.
      CHECK(out.roll == 0.0);
      CHECK(out.pitch == 0.0);
      CHECK(out.yaw == Approx(0.3));
      CHECK(out.thrust == Approx(std::max(s.mass * (kG + az), s.min_thrust)).epsilon(1e-12));
    }
  }
}

TEST_CASE("exact map: limits keep the vertical component first", "[attitude_map]") {
  auto s = testSettings();
  SECTION("tilt limit") {
    const mpc::AttitudeThrustMap<double> map(s);
    mpc::AttitudeCommand<double> out;
    REQUIRE(map.exact(Eigen::Vector3d(20.0, 0, 0), out) == AttitudeMapStatus::Limited);
    // expected: pitch = max_tilt and thrust m g / cos(max_tilt), because the vertical part m g
    // is kept and only the horizontal part shrinks until the tilt limit holds.
    CHECK(out.limited);
    CHECK(out.pitch == Approx(s.max_tilt).epsilon(1e-12));
    CHECK(out.roll == Approx(0).margin(1e-15));
    CHECK(out.thrust * std::cos(out.pitch) == Approx(s.mass * kG).epsilon(1e-12));
  }
  SECTION("total thrust limit with a generous tilt limit") {
    s.max_tilt = 60.0 * kPi / 180.0;
    s.max_thrust = 19.0;
    const mpc::AttitudeThrustMap<double> map(s);
    mpc::AttitudeCommand<double> out;
    const Eigen::Vector3d a(15.0, 5.0, 2.0);
    REQUIRE(map.exact(a, out) == AttitudeMapStatus::Limited);
    // expected: |t| = max_thrust with t_z = m (a_z + g) and the horizontal direction unchanged,
    // because altitude is served first and the horizontal part only shrinks.
    const Eigen::Vector3d t = out.thrust * bodyZ(out.roll, out.pitch, out.yaw);
    CHECK(out.thrust == Approx(s.max_thrust).epsilon(1e-12));
    CHECK(t.z() == Approx(s.mass * (a.z() + kG)).epsilon(1e-12));
    CHECK(t.x() * a.y() - t.y() * a.x() == Approx(0).margin(1e-12));
    CHECK(t.x() > 0.0);
  }
  SECTION("vertical above max thrust") {
    const mpc::AttitudeThrustMap<double> map(s);
    mpc::AttitudeCommand<double> out;
    REQUIRE(map.exact(Eigen::Vector3d(3.0, 0, 50.0), out) == AttitudeMapStatus::Limited);
    // expected: level at max thrust, because no thrust is left for the horizontal part.
    CHECK(out.thrust == Approx(s.max_thrust));
    CHECK(out.pitch == Approx(0).margin(1e-15));
    CHECK(out.thrust_normalised ==
          Approx(s.hover_thrust_normalised * s.max_thrust / (s.mass * kG)));
    // expected: normalised thrust clipped to 1, because 0.8 * 30 N / 12.75 N = 1.88 is beyond
    // the actuator range (PX4 convention).
    auto strong_hover = s;
    strong_hover.hover_thrust_normalised = 0.8;
    const mpc::AttitudeThrustMap<double> map2(strong_hover);
    REQUIRE(map2.exact(Eigen::Vector3d(0, 0, 50.0), out) == AttitudeMapStatus::Limited);
    CHECK(out.thrust_normalised == 1.0);
  }
  SECTION("vertical below min thrust") {
    const mpc::AttitudeThrustMap<double> map(s);
    mpc::AttitudeCommand<double> out;
    REQUIRE(map.exact(Eigen::Vector3d(1.0, 0, -9.7), out) == AttitudeMapStatus::Limited);
    // expected: t_z raised to min_thrust and tilt at most max_tilt, because min_thrust <= t_z.
    CHECK(out.thrust * std::cos(out.roll) * std::cos(out.pitch) ==
          Approx(s.min_thrust).epsilon(1e-12));
    CHECK(tilt(out) <= s.max_tilt + 1e-12);
  }
  SECTION("random large commands respect every limit") {
    const unsigned seed = GENERATE(5u, 6u, 77u);
    CAPTURE(seed);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-40.0, 40.0), yaw(-kPi, kPi);
    s.max_tilt = 45.0 * kPi / 180.0;
    s.max_thrust = 25.0;
    const mpc::AttitudeThrustMap<double> map(s);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d a = draw3(u, rng).cwiseProduct(Eigen::Vector3d(1.0, 1.0, 0.5));
      const double psi = yaw(rng);
      CAPTURE(a.transpose(), psi);
      mpc::AttitudeCommand<double> out;
      const auto status = map.exact(a, out, psi);
      REQUIRE(allFinite(out));
      const double t_z = s.mass * (a.z() + kG);
      if (t_z <= 0.0) {
        CHECK(status == AttitudeMapStatus::BelowFreeFall);
        continue;
      }
      REQUIRE(succeeded(status));
      CHECK(tilt(out) <= s.max_tilt + 1e-12);
      CHECK(out.thrust >= s.min_thrust - 1e-12);
      CHECK(out.thrust <= s.max_thrust + 1e-12);
      const Eigen::Vector3d t = out.thrust * bodyZ(out.roll, out.pitch, out.yaw);
      // vertical first: the clipped vertical demand is met exactly
      CHECK(t.z() == Approx(std::min(std::max(t_z, s.min_thrust), s.max_thrust)).epsilon(1e-12));
      // horizontal direction kept (or shrunk to nothing)
      CHECK(t.x() * a.y() - t.y() * a.x() == Approx(0).margin(1e-9));
      CHECK(t.x() * a.x() + t.y() * a.y() >= -1e-12);
      CHECK(out.limited == (status == AttitudeMapStatus::Limited));
    }
  }
}

TEMPLATE_TEST_CASE("exact map: a saturated thrust never exceeds max_thrust, not by an ulp",
                   "[attitude_map]", float, double) {
  // At the cap |(h, v)| equals max_thrust only up to rounding; found by a
  // random search with the default settings (a = (−30, −15, 7.5) in double).
  const mpc::AttitudeThrustMap<TestType> map;
  const TestType max_thrust = map.settings().max_thrust;
  int saturated = 0;
  for (int ix = -60; ix <= 60; ++ix) {
    for (int iz = 0; iz <= 40; ++iz) {
      const Eigen::Matrix<TestType, 3, 1> a(TestType(0.5) * TestType(ix),
                                            TestType(0.25) * TestType(ix),
                                            TestType(0.25) * TestType(iz));
      mpc::AttitudeCommand<TestType> out;
      map.exact(a, out);
      saturated += out.limited;
      INFO("a = " << a.transpose());
      REQUIRE(out.thrust <= max_thrust);
    }
  }
  CHECK(saturated > 1000);
}

TEMPLATE_TEST_CASE("maps: the returned angles' tilt never exceeds max_tilt, not by an ulp",
                   "[attitude_map][affine]", float, double) {
  // The tilt of (roll, pitch) as returned, in long double: at the cap an arctangent of the
  // capped ratio rounded above max_tilt for about one request in nine (found by a review).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int capped = 0;
  for (int i = 1; i <= 157; ++i) {
    mpc::AttitudeThrustMapSettings<TestType> s;
    s.max_tilt = TestType(i) * TestType(0.00999);  // up to 1.568, next to pi/2
    s.max_thrust = TestType(1e6);
    const mpc::AttitudeThrustMap<TestType> map(s);
    const auto coefficients = map.smallAngleCoefficients();
    for (int d = 0; d < 40; ++d) {
      const double angle = d < 4 ? d * kPi / 2 : 2 * kPi * unit(rng);
      const double length = std::pow(10.0, 6 * unit(rng) - 2);
      const Eigen::Matrix<TestType, 3, 1> a(TestType(length * std::cos(angle)),
                                            TestType(length * std::sin(angle)),
                                            TestType(20 * unit(rng) - 5));
      const TestType yaw = d % 3 == 0 ? TestType(0) : TestType(6 * unit(rng) - 3);
      for (int map_kind = 0; map_kind < 2; ++map_kind) {
        mpc::AttitudeCommand<TestType> out;
        const AttitudeMapStatus status =
            map_kind == 0 ? map.exact(a, out, yaw) : map.affine(a, coefficients, out, yaw);
        REQUIRE(mpc::succeeded(status));
        const long double cr = std::cos(static_cast<long double>(out.roll));
        const long double sr = std::sin(static_cast<long double>(out.roll));
        const long double cp = std::cos(static_cast<long double>(out.pitch));
        const long double sp = std::sin(static_cast<long double>(out.pitch));
        const long double tilt = std::atan2(std::hypot(cr * sp, sr), cr * cp);
        INFO("max_tilt " << s.max_tilt << ", a = " << a.transpose() << ", yaw " << yaw
                         << (map_kind == 0 ? ", exact" : ", affine"));
        REQUIRE(tilt <= static_cast<long double>(s.max_tilt));
        capped += out.limited;
      }
    }
  }
  CHECK(capped > 5000);
}

TEMPLATE_TEST_CASE("maps: a heading of pi has one value, +pi", "[attitude_map][ned]", float,
                   double) {
  // atan2 gives -pi for a sine of -0: -pi and +pi, one heading, came out as two values.
  const mpc::AttitudeThrustMap<TestType> map;
  const TestType pi = mpc::detail::pi<TestType>();
  const Eigen::Matrix<TestType, 3, 1> a(TestType(1), TestType(0), TestType(0));
  for (const TestType yaw : {-pi, pi, TestType(3) * pi, -TestType(3) * pi}) {
    mpc::AttitudeCommand<TestType> out;
    REQUIRE(map.exact(a, out, yaw) == AttitudeMapStatus::Success);
    INFO("yaw " << yaw);
    CHECK(out.yaw > -pi);
    CHECK(std::abs(out.yaw) > TestType(3));
    mpc::NedFrdSetpoint<TestType> ned;
    REQUIRE(mpc::toNedFrd(map, out, ned, mpc::WorldFrame::NorthWestUp) ==
            AttitudeMapStatus::Success);
    CHECK(ned.yaw > -pi);
    CHECK(ned.yaw <= pi);
  }
  CHECK(mpc::detail::wrapAngle(-pi) > -pi);
  if (std::is_same<TestType, double>::value) {  // float's nearest to pi is above it: it wraps
    CHECK(mpc::detail::wrapAngle(-pi) == pi);
    CHECK(mpc::detail::wrapAngle(pi) == pi);
  }
}

TEMPLATE_TEST_CASE("settings validation: subnormal mass, gravity or hover thrust is refused",
                   "[attitude_map]", float, double) {
  // A subnormal mass made 1/m infinite (every affine call refused) and cost the tilt limit its
  // digits; m g underflowing to 0 passed "min_thrust <= m g" (found by a review).
  constexpr TestType tiny = std::numeric_limits<TestType>::denorm_min() * TestType(64);
  constexpr TestType root_of_smallest =
      std::is_same<TestType, float>::value ? TestType(1e-20) : TestType(1e-160);
  mpc::AttitudeThrustMapSettings<TestType> s;
  s.min_thrust = TestType(0);
  s.max_thrust = TestType(1);
  s.mass = tiny;
  CHECK(mpc::validate(s) == AttitudeMapStatus::InvalidSettings);
  s.mass = TestType(0.05);
  s.gravity = tiny;
  CHECK(mpc::validate(s) == AttitudeMapStatus::InvalidSettings);
  s.mass = root_of_smallest;  // both normal, their product m g below the smallest normal
  s.gravity = root_of_smallest;
  CHECK(mpc::validate(s) == AttitudeMapStatus::InvalidSettings);
  const mpc::AttitudeThrustMap<TestType> map(s);
  mpc::AttitudeCommand<TestType> out;
  CHECK(map.exact(Eigen::Matrix<TestType, 3, 1>::Zero(), out) ==
        AttitudeMapStatus::InvalidSettings);
  s.mass = std::numeric_limits<TestType>::min() * TestType(4);  // the smallest normal ones pass
  s.gravity = TestType(1);
  s.max_thrust = TestType(1);
  CHECK(mpc::validate(s) == AttitudeMapStatus::Success);
}

TEST_CASE("exact map: thrust pointing down and below free fall", "[attitude_map]") {
  const auto s = testSettings();
  const mpc::AttitudeThrustMap<double> map(s);
  mpc::AttitudeCommand<double> out;
  const Eigen::Vector3d a = GENERATE(Eigen::Vector3d(0, 0, -kG),          // zero thrust
                                     Eigen::Vector3d(0, 0, -2 * kG),      // thrust straight down
                                     Eigen::Vector3d(1e-3, 0, -2 * kG),   // almost opposite
                                     Eigen::Vector3d(3.0, -4.0, -15.0));  // down and sideways
  CAPTURE(a.transpose());
  // expected: BelowFreeFall, level attitude at the requested yaw and min thrust, because thrust
  // cannot pull down and level flight at low thrust is the safe answer.
  REQUIRE(map.exact(a, out, 0.5) == AttitudeMapStatus::BelowFreeFall);
  CHECK(allFinite(out));
  CHECK(out.roll == 0.0);
  CHECK(out.pitch == 0.0);
  CHECK(out.yaw == Approx(0.5));
  CHECK(out.thrust == s.min_thrust);
  CHECK(out.limited);
  CHECK_FALSE(mpc::succeeded(AttitudeMapStatus::BelowFreeFall));
}

TEST_CASE("exact map: NaN, Inf and overflowing input", "[attitude_map]") {
  const auto s = testSettings();
  const mpc::AttitudeThrustMap<double> map(s);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  mpc::AttitudeCommand<double> out;
  SECTION("non-finite acceleration or yaw") {
    const int which = GENERATE(range(0, 5));
    CAPTURE(which);
    Eigen::Vector3d a(1.0, 1.0, 1.0);
    double yaw = 0.2;
    if (which < 3) a(which) = nan;
    if (which == 3) a(0) = -inf;
    if (which == 4) yaw = nan;
    // expected: InvalidInput with level attitude and hover thrust, because nothing in the input
    // can be trusted; the yaw is kept when it is finite.
    REQUIRE(map.exact(a, out, yaw) == AttitudeMapStatus::InvalidInput);
    CHECK(allFinite(out));
    CHECK(out.roll == 0.0);
    CHECK(out.pitch == 0.0);
    CHECK(out.yaw == Approx(which == 4 ? 0.0 : 0.2));
    CHECK(out.thrust == Approx(s.mass * kG));
    CHECK(out.thrust_normalised == Approx(s.hover_thrust_normalised));
    CHECK(out.limited);
  }
  SECTION("huge finite input") {
    mpc::AttitudeThrustMapSettings<double> heavy = s;
    heavy.mass = 3.0;
    heavy.max_thrust = 60.0;
    const mpc::AttitudeThrustMap<double> heavy_map(heavy);
    // m * 1e308 overflows to Inf: expected InvalidInput (finite fallback), not a NaN.
    const auto status = heavy_map.exact(Eigen::Vector3d(1e308, -1e308, 0.0), out);
    CHECK((status == AttitudeMapStatus::InvalidInput || status == AttitudeMapStatus::Limited));
    CHECK(allFinite(out));
    // without overflow the limits simply apply
    REQUIRE(map.exact(Eigen::Vector3d(1e300, 0, 0), out) == AttitudeMapStatus::Limited);
    CHECK(out.pitch == Approx(s.max_tilt));
  }
  SECTION("acceleration() of a NaN command") {
    mpc::AttitudeCommand<double> bad;
    bad.thrust = nan;
    Eigen::Vector3d a;
    CHECK(map.acceleration(bad, a) == AttitudeMapStatus::InvalidInput);
    CHECK(a.isZero());
  }
}

TEST_CASE("affine map: small-angle limit of the exact map", "[attitude_map][affine]") {
  const auto s = testSettings();
  const mpc::AttitudeThrustMap<double> map(s);
  const auto c = map.smallAngleCoefficients();
  // expected: m_x = g, m_y = -g, m_z = 1/m, c_z = -g, because sin(x) ~ x and cos(x) ~ 1 in
  // a = (T/m) (cos phi sin theta, -sin phi, cos phi cos theta) - g e_z.
  CHECK(c.m_x == kG);
  CHECK(c.m_y == -kG);
  CHECK(c.m_z == Approx(1.0 / s.mass));
  CHECK(c.c_x == 0.0);
  CHECK(c.c_y == 0.0);
  CHECK(c.c_z == -kG);
  CHECK(mpc::validate(c) == AttitudeMapStatus::Success);

  mpc::AttitudeCommand<double> out;
  SECTION("hover and signs") {
    REQUIRE(map.affine(Eigen::Vector3d::Zero(), c, out) == AttitudeMapStatus::Success);
    CHECK(out.roll == 0.0);
    CHECK(out.pitch == 0.0);
    CHECK(out.thrust == Approx(s.mass * kG));
    CHECK(out.thrust_normalised == Approx(s.hover_thrust_normalised));
    REQUIRE(map.affine(Eigen::Vector3d(1.0, 0, 0), c, out) == AttitudeMapStatus::Success);
    CHECK(out.pitch == Approx(1.0 / kG));  // +x -> positive pitch, same sign as exact()
    CHECK(out.roll == 0.0);
    REQUIRE(map.affine(Eigen::Vector3d(0, 1.0, 0), c, out) == AttitudeMapStatus::Success);
    CHECK(out.roll == Approx(-1.0 / kG));  // +y -> negative roll
    CHECK(out.pitch == 0.0);
  }
  SECTION("acceleration error is O(angle^2)") {
    const unsigned seed = GENERATE(2u, 13u, 31u);
    CAPTURE(seed);
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    const Eigen::Vector3d direction = draw3(n, rng).normalized();
    const double yaw = 0.7 * n(rng);
    double previous_ratio = 0.0;
    for (const double eps : {1e-1, 1e-2, 1e-3}) {
      // |a| = eps g gives angles of about eps rad.
      const Eigen::Vector3d a = eps * kG * direction;
      CAPTURE(eps, yaw);
      REQUIRE(map.affine(a, c, out, yaw) == AttitudeMapStatus::Success);
      Eigen::Vector3d back;
      REQUIRE(map.acceleration(out, back) == AttitudeMapStatus::Success);
      const double ratio = (back - a).norm() / (eps * eps);
      // expected: error / eps^2 bounded by a few g, because the neglected terms are products of
      // two small quantities (angle^2 g, angle a_z).
      CHECK(ratio < 3.0 * kG);
      if (previous_ratio > 0.0) {
        CHECK(ratio == Approx(previous_ratio).epsilon(0.5));  // quadratic, not linear, scaling
      }
      previous_ratio = ratio;
    }
  }
  SECTION("limits") {
    const double az = GENERATE(-3.0, 0.0, 20.0);
    CAPTURE(az);
    // expected: hypot(roll, pitch) <= max_tilt, hence true tilt <= max_tilt, and the command
    // direction kept, because the angles are scaled together.
    const auto status = map.affine(Eigen::Vector3d(12.0, -9.0, az), c, out);
    REQUIRE(status == AttitudeMapStatus::Limited);
    CHECK(std::hypot(out.roll, out.pitch) == Approx(s.max_tilt).epsilon(1e-12));
    CHECK(tilt(out) <= s.max_tilt);
    CHECK(out.pitch / (12.0 / kG) == Approx(out.roll / (9.0 / kG)).epsilon(1e-12));
    CHECK(out.thrust <= s.max_thrust);
    CHECK(out.thrust >= s.min_thrust);
  }
  SECTION("below free fall and bad input") {
    CHECK(map.affine(Eigen::Vector3d(0, 0, -kG - 0.1), c, out) == AttitudeMapStatus::BelowFreeFall);
    CHECK(out.thrust == s.min_thrust);
    CHECK(out.pitch == 0.0);
    CHECK(map.affine(Eigen::Vector3d(std::nan(""), 0, 0), c, out) ==
          AttitudeMapStatus::InvalidInput);
    CHECK(allFinite(out));
    auto bad = c;
    bad.m_z = 0.0;
    CHECK(map.affine(Eigen::Vector3d::Zero(), bad, out) == AttitudeMapStatus::InvalidCoefficients);
    CHECK(allFinite(out));
    CHECK(out.thrust == Approx(s.mass * kG));
    bad = c;
    bad.m_x = std::numeric_limits<double>::infinity();
    CHECK(mpc::validate(bad) == AttitudeMapStatus::InvalidCoefficients);
    bad = c;
    bad.thrust_curve.count = 3;  // zero breakpoints: not strictly increasing
    CHECK(mpc::validate(bad) == AttitudeMapStatus::InvalidCoefficients);
  }
}

TEMPLATE_TEST_CASE("maps: a horizontal request whose length overflows keeps its direction",
                   "[attitude_map][affine]", float, double) {
  // Each component finite, |(a_x, a_y)| beyond the largest finite number: the shrink to the
  // tilt cap must still point along (1, 1), as for any smaller request (it went level).
  using S = TestType;
  const mpc::AttitudeThrustMap<S> map(testSettings<S>());
  // m·a stays finite (m = 1.3 kg), |m·(a_x, a_y)| = 1.06 times the largest number.
  const S huge = S(0.75) * std::numeric_limits<S>::max() / S(1.3);
  mpc::AttitudeCommand<S> at_huge, at_moderate;
  REQUIRE(map.exact(Eigen::Matrix<S, 3, 1>(huge, huge, 0), at_huge) == AttitudeMapStatus::Limited);
  REQUIRE(map.exact(Eigen::Matrix<S, 3, 1>(1e3, 1e3, 0), at_moderate) ==
          AttitudeMapStatus::Limited);
  CHECK(at_huge.roll == Approx(at_moderate.roll).epsilon(1e-4));
  CHECK(at_huge.pitch == Approx(at_moderate.pitch).epsilon(1e-4));
  CHECK(at_huge.roll < S(-0.1));
  // affine(): angles a / m of 0.75 times the largest number each, their hypot beyond it.
  auto c = map.smallAngleCoefficients();
  c.m_x = S(0.5);
  c.m_y = S(-0.5);
  const S large = S(0.375) * std::numeric_limits<S>::max();
  REQUIRE(map.affine(Eigen::Matrix<S, 3, 1>(large, large, 0), c, at_huge) ==
          AttitudeMapStatus::Limited);
  REQUIRE(map.affine(Eigen::Matrix<S, 3, 1>(1e3, 1e3, 0), c, at_moderate) ==
          AttitudeMapStatus::Limited);
  CHECK(at_huge.roll == Approx(at_moderate.roll).epsilon(1e-5));
  CHECK(at_huge.pitch == Approx(at_moderate.pitch).epsilon(1e-5));
  CHECK(std::hypot(at_huge.roll, at_huge.pitch) <= testSettings<S>().max_tilt * S(1.00001));
}

TEMPLATE_TEST_CASE("affine map: a thrust curve with a segment longer than the range is refused",
                   "[attitude_map][affine]", float, double) {
  // Both columns finite and increasing, but thrust(1) − thrust(0) overflows: no input can be
  // interpolated on it, so validate() refuses it instead of affine() failing every input.
  using S = TestType;
  const mpc::AttitudeThrustMap<S> map(testSettings<S>());
  auto c = map.smallAngleCoefficients();
  const S huge = S(0.9) * std::numeric_limits<S>::max();
  c.thrust_curve.count = 2;
  c.thrust_curve.thrust.template head<2>() << -huge, huge;
  c.thrust_curve.acceleration.template head<2>() << S(-1), S(1);
  CHECK(mpc::validate(c) == AttitudeMapStatus::InvalidCoefficients);
  c.thrust_curve.thrust.template head<2>() << S(-1), S(30);
  c.thrust_curve.acceleration.template head<2>() << -huge, huge;
  CHECK(mpc::validate(c) == AttitudeMapStatus::InvalidCoefficients);
  c.thrust_curve.acceleration.template head<2>() << S(-20), S(20);
  CHECK(mpc::validate(c) == AttitudeMapStatus::Success);
  mpc::AttitudeCommand<S> out;
  CHECK(map.affine(Eigen::Matrix<S, 3, 1>(0, 0, 1), c, out) == AttitudeMapStatus::Success);
}

TEST_CASE("tilt bound used by the affine map", "[attitude_map][affine]") {
  // expected: acos(cos a cos b) <= hypot(a, b) for legs below pi/2, because a right spherical
  // triangle's hypotenuse is no longer than the planar one; the affine limit relies on it.
  std::mt19937 rng(17u);
  std::uniform_real_distribution<double> leg(-1.5, 1.5);
  for (int i = 0; i < 10000; ++i) {
    const double a = leg(rng), b = leg(rng);
    CAPTURE(a, b);
    REQUIRE(std::acos(std::cos(a) * std::cos(b)) <= std::hypot(a, b) + 1e-12);
  }
}

namespace {

/// Synthetic log: attitudes, thrusts and world accelerations from a known heading-frame affine
/// model plus Gaussian noise.
struct SyntheticLog {
  Eigen::MatrixXd attitudes;      // k x 3
  Eigen::VectorXd thrusts;        // k
  Eigen::MatrixXd accelerations;  // k x 3
};

SyntheticLog makeLog(const mpc::AffineCoefficients<double>& c, int k, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-0.3, 0.3), yaw(-kPi, kPi), thrust(8.0, 18.0);
  std::normal_distribution<double> n(0.0, noise);
  SyntheticLog log{Eigen::MatrixXd(k, 3), Eigen::VectorXd(k), Eigen::MatrixXd(k, 3)};
  for (int i = 0; i < k; ++i) {
    const double roll = angle(rng), pitch = angle(rng), psi = yaw(rng), t = thrust(rng);
    const Eigen::Vector3d heading =
        Eigen::Vector3d(c.m_x * pitch + c.c_x, c.m_y * roll + c.c_y, c.m_z * t + c.c_z) +
        draw3(n, rng);
    log.attitudes.row(i) << roll, pitch, psi;
    log.thrusts(i) = t;
    log.accelerations.row(i) = (rotZ(psi) * heading).transpose();
  }
  return log;
}

}  // namespace

TEST_CASE("affine fit", "[attitude_map][fit]") {
  mpc::AffineCoefficients<double> truth;
  truth.m_x = 9.5;
  truth.c_x = 0.12;
  truth.m_y = -9.7;
  truth.c_y = -0.05;
  truth.m_z = 0.8;
  truth.c_z = -9.6;

  SECTION("recovers known coefficients from noisy samples") {
    const unsigned seed = GENERATE(1u, 2u, 3u, 4u);
    CAPTURE(seed);
    const int k = 400;
    const double sigma = 0.05;
    const auto log = makeLog(truth, k, sigma, seed);
    mpc::AffineFit<double> fit;
    REQUIRE(mpc::fitAffine(log.attitudes, log.thrusts, log.accelerations, fit) ==
            AttitudeMapStatus::Success);
    CHECK(fit.status == AttitudeMapStatus::Success);
    CHECK(fit.samples == k);
    // Tolerance: 6 standard errors of an OLS slope, sigma / (sqrt(k) std(x)); std of U(-a, a)
    // is a / sqrt(3); intercept standard error is about sigma / sqrt(k) times (1 + mean^2/var)^0.5.
    const double se_angle = sigma / (std::sqrt(double(k)) * 0.3 / std::sqrt(3.0));
    const double se_thrust = sigma / (std::sqrt(double(k)) * 5.0 / std::sqrt(3.0));
    CHECK(std::abs(fit.coefficients.m_x - truth.m_x) < 6 * se_angle);
    CHECK(std::abs(fit.coefficients.m_y - truth.m_y) < 6 * se_angle);
    CHECK(std::abs(fit.coefficients.m_z - truth.m_z) < 6 * se_thrust);
    CHECK(std::abs(fit.coefficients.c_x - truth.c_x) < 6 * sigma / std::sqrt(double(k)));
    CHECK(std::abs(fit.coefficients.c_y - truth.c_y) < 6 * sigma / std::sqrt(double(k)));
    CHECK(std::abs(fit.coefficients.c_z - truth.c_z) < 6 * se_thrust * 13.0 * 1.1);
    // expected: residual RMS about the noise level on every axis, because the model is right.
    for (int axis = 0; axis < 3; ++axis) {
      CAPTURE(axis);
      CHECK(fit.residual_rms(axis) == Approx(sigma).epsilon(0.15));
    }
    CHECK(mpc::validate(fit.coefficients) == AttitudeMapStatus::Success);
  }
  SECTION("float samples and float result") {
    const auto log = makeLog(truth, 200, 0.01, 9u);
    mpc::AffineFit<float> fit;
    REQUIRE(mpc::fitAffine(log.attitudes.cast<float>(), log.thrusts.cast<float>(),
                           log.accelerations.cast<float>(), fit) == AttitudeMapStatus::Success);
    CHECK(fit.coefficients.m_x == Approx(truth.m_x).epsilon(0.01));
    CHECK(fit.coefficients.m_z == Approx(truth.m_z).epsilon(0.01));
  }
  SECTION("exact-model samples give roughly the small-angle coefficients") {
    // Samples of the true rigid body at small angles: the fit should land near g, -g, 1/m, -g.
    std::mt19937 rng(5u);
    std::uniform_real_distribution<double> angle(-0.05, 0.05), thrust(11.0, 14.0);
    const int k = 300;
    Eigen::MatrixXd att(k, 3), acc(k, 3);
    Eigen::VectorXd t(k);
    for (int i = 0; i < k; ++i) {
      att.row(i) << angle(rng), angle(rng), 0.0;
      t(i) = thrust(rng);
      acc.row(i) =
          mpc::detail::rigidBodyAcceleration(att(i, 0), att(i, 1), 0.0, t(i), 1.3, kG).transpose();
    }
    mpc::AffineFit<double> fit;
    REQUIRE(mpc::fitAffine(att, t, acc, fit) == AttitudeMapStatus::Success);
    CHECK(fit.coefficients.m_x == Approx(kG).epsilon(0.05));
    CHECK(fit.coefficients.m_y == Approx(-kG).epsilon(0.05));
    CHECK(fit.coefficients.m_z == Approx(1.0 / 1.3).epsilon(0.01));
  }
  SECTION("degenerate inputs") {
    const auto log = makeLog(truth, 50, 0.05, 8u);
    mpc::AffineFit<double> fit;
    // expected: TooFewSamples, because two points leave no residual to judge the fit by.
    CHECK(mpc::fitAffine(log.attitudes.topRows(2), log.thrusts.head(2),
                         log.accelerations.topRows(2), fit) == AttitudeMapStatus::TooFewSamples);
    CHECK(fit.status == AttitudeMapStatus::TooFewSamples);
    CHECK(mpc::fitAffine(log.attitudes.topRows(0), log.thrusts.head(0),
                         log.accelerations.topRows(0), fit) == AttitudeMapStatus::TooFewSamples);
    // expected: DegenerateSamples, because a constant pitch (collinear design) fixes no slope.
    Eigen::MatrixXd att = log.attitudes;
    att.col(1).setConstant(0.1);
    CHECK(mpc::fitAffine(att, log.thrusts, log.accelerations, fit) ==
          AttitudeMapStatus::DegenerateSamples);
    CHECK(fit.residual_rms.isZero());
    att = log.attitudes;
    att.col(0).setZero();
    CHECK(mpc::fitAffine(att, log.thrusts, log.accelerations, fit) ==
          AttitudeMapStatus::DegenerateSamples);
    Eigen::VectorXd t = log.thrusts;
    t.setConstant(12.0);
    CHECK(mpc::fitAffine(log.attitudes, t, log.accelerations, fit) ==
          AttitudeMapStatus::DegenerateSamples);
    // expected: InvalidInput for mismatched sizes or a NaN sample.
    CHECK(mpc::fitAffine(log.attitudes, log.thrusts.head(49), log.accelerations, fit) ==
          AttitudeMapStatus::InvalidInput);
    CHECK(mpc::fitAffine(log.attitudes.leftCols(2), log.thrusts, log.accelerations, fit) ==
          AttitudeMapStatus::InvalidInput);
    Eigen::MatrixXd acc = log.accelerations;
    acc(10, 2) = std::numeric_limits<double>::quiet_NaN();
    CHECK(mpc::fitAffine(log.attitudes, log.thrusts, acc, fit) == AttitudeMapStatus::InvalidInput);
    CHECK(fit.coefficients.m_x == mpc::AffineCoefficients<double>{}.m_x);  // documented default
    // expected: NotMonotone, because more thrust giving less lift cannot be inverted.
    acc = log.accelerations;
    acc.col(2) = -acc.col(2);
    CHECK(mpc::fitAffine(log.attitudes, log.thrusts, acc, fit) == AttitudeMapStatus::NotMonotone);
    CHECK(fit.coefficients.m_z < 0.0);
  }
}

namespace {

/// A monotone, clearly non-linear thrust curve: a_z = 0.04 T^2 + 0.3 T - 9.81 on T in [2, 18]
/// (slope 0.08 T + 0.3 > 0).
double trueCurve(double t) { return 0.04 * t * t + 0.3 * t - 9.81; }

}  // namespace

TEST_CASE("piecewise-linear thrust fit", "[attitude_map][fit]") {
  const unsigned seed = GENERATE(21u, 22u, 23u);
  CAPTURE(seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> thrust(2.0, 18.0);
  const double sigma = 0.02;
  std::normal_distribution<double> noise(0.0, sigma);
  const int k = 600;
  Eigen::VectorXd t(k), a(k);
  Eigen::MatrixXd att = Eigen::MatrixXd::Zero(k, 3), acc = Eigen::MatrixXd::Zero(k, 3);
  for (int i = 0; i < k; ++i) {
    t(i) = thrust(rng);
    a(i) = trueCurve(t(i)) + noise(rng);
    att.row(i) << 0.1 * noise(rng), 0.1 * noise(rng), 0.0;  // x/y axes irrelevant here
    acc(i, 0) = 9.81 * att(i, 1);
    acc(i, 1) = -9.81 * att(i, 0);
    acc(i, 2) = a(i);
  }

  SECTION("recovers the curve better than one straight line") {
    mpc::PiecewiseThrustFit<double> pw;
    REQUIRE(mpc::fitPiecewiseThrust(t, a, 8, pw) == AttitudeMapStatus::Success);
    REQUIRE(pw.curve.count == 9);
    mpc::AffineFit<double> line;
    REQUIRE(mpc::fitAffine(att, t, acc, line) == AttitudeMapStatus::Success);
    CAPTURE(pw.residual_rms, line.residual_rms(2));
    // expected: piecewise RMS near the noise (the chord error of a quadratic over 2 N segments is
    // at most 0.04 * 2^2 / 8 = 0.02), far below the straight line's, because the curve bends.
    CHECK(pw.residual_rms < 2.5 * sigma);
    CHECK(pw.residual_rms < 0.25 * line.residual_rms(2));
    for (double x = 2.5; x < 17.5; x += 0.5) {
      CAPTURE(x);
      CHECK(std::abs(mpc::detail::piecewiseLinear(pw.curve.thrust, pw.curve.acceleration,
                                                  pw.curve.count, x) -
                     trueCurve(x)) < 0.05);
    }
    // the affine map inverts the curve
    mpc::AffineCoefficients<double> c = line.coefficients;
    c.thrust_curve = pw.curve;
    REQUIRE(mpc::validate(c) == AttitudeMapStatus::Success);
    mpc::AttitudeThrustMapSettings<double> s;
    s.mass = 1.0;
    s.min_thrust = 0.5;
    s.max_thrust = 20.0;
    const mpc::AttitudeThrustMap<double> map(s);
    for (const double az : {-8.0, -3.0, 0.0, 2.0, 8.0}) {
      CAPTURE(az);
      mpc::AttitudeCommand<double> out;
      REQUIRE(map.affine(Eigen::Vector3d(0, 0, az), c, out) == AttitudeMapStatus::Success);
      // expected: the true curve at the chosen thrust gives back a_z, because the map uses the
      // fitted curve's exact inverse.
      CHECK(trueCurve(out.thrust) == Approx(az).margin(0.05));
    }
  }
  SECTION("given breakpoints") {
    Eigen::VectorXd knots(5);
    knots << 2.0, 5.0, 9.0, 13.0, 18.0;
    mpc::PiecewiseThrustFit<double> pw;
    REQUIRE(mpc::fitPiecewiseThrust(t, a, knots, pw) == AttitudeMapStatus::Success);
    CHECK(pw.curve.thrust.head(5) == knots);
    CHECK(pw.residual_rms < 0.1);
    // and in float
    mpc::PiecewiseThrustFit<float> pwf;
    REQUIRE(mpc::fitPiecewiseThrust(t.cast<float>(), a.cast<float>(), knots.cast<float>(), pwf) ==
            AttitudeMapStatus::Success);
    CHECK(pwf.residual_rms < 0.1f);
  }
  SECTION("not monotone") {
    Eigen::VectorXd bent = a;
    for (int i = 0; i < k; ++i) {
      bent(i) = -std::abs(t(i) - 10.0) + noise(rng);  // rises then falls: not invertible
    }
    mpc::PiecewiseThrustFit<double> pw;
    CHECK(mpc::fitPiecewiseThrust(t, bent, 4, pw) == AttitudeMapStatus::NotMonotone);
    CHECK(pw.curve.count == 5);  // kept for inspection
    mpc::AffineCoefficients<double> c;
    c.thrust_curve = pw.curve;
    CHECK(mpc::validate(c) == AttitudeMapStatus::InvalidCoefficients);
  }
  SECTION("degenerate inputs") {
    mpc::PiecewiseThrustFit<double> pw;
    CHECK(mpc::fitPiecewiseThrust(t.head(5), a.head(5), 8, pw) == AttitudeMapStatus::TooFewSamples);
    CHECK(mpc::fitPiecewiseThrust(t, a, 0, pw) == AttitudeMapStatus::InvalidInput);
    CHECK(mpc::fitPiecewiseThrust(t, a, 16, pw) == AttitudeMapStatus::InvalidInput);
    CHECK(mpc::fitPiecewiseThrust(t, a.head(10), 4, pw) == AttitudeMapStatus::InvalidInput);
    Eigen::VectorXd same = Eigen::VectorXd::Constant(k, 9.0);
    CHECK(mpc::fitPiecewiseThrust(same, a, 4, pw) == AttitudeMapStatus::DegenerateSamples);
    // expected: DegenerateSamples when no sample lies near an inner breakpoint, because its
    // value is then undetermined.
    Eigen::VectorXd knots(4);
    knots << 0.0, 19.0, 20.0, 21.0;  // every sample in the first segment
    CHECK(mpc::fitPiecewiseThrust(t, a, knots, pw) == AttitudeMapStatus::DegenerateSamples);
    knots << 2.0, 5.0, 5.0, 18.0;  // not strictly increasing
    CHECK(mpc::fitPiecewiseThrust(t, a, knots, pw) == AttitudeMapStatus::InvalidInput);
    Eigen::VectorXd with_nan = a;
    with_nan(3) = std::numeric_limits<double>::quiet_NaN();
    CHECK(mpc::fitPiecewiseThrust(t, with_nan, 4, pw) == AttitudeMapStatus::InvalidInput);
  }
}

TEMPLATE_TEST_CASE("calibration: huge, overflowing, mismatched and aliased samples",
                   "[attitude_map][fit]", float, double) {
  // Found by a review: a residual whose square overflowed gave Success with an infinite RMS
  // (the piecewise fit) or DegenerateSamples (the affine fit); a rotation that overflowed and
  // sizes that disagree were not InvalidInput; breakpoints too close to differ were
  // InvalidInput; a refit from the fit's own breakpoints read them after they were reset.
  using Vector = Eigen::Matrix<TestType, Eigen::Dynamic, 1>;
  using Matrix = Eigen::Matrix<TestType, Eigen::Dynamic, Eigen::Dynamic>;
  const TestType huge = std::is_same<TestType, float>::value ? TestType(1e20) : TestType(1e160);
  Vector thrust(6), a_z(6);
  thrust << 1, 2, 3, 4, 5, 6;
  a_z << TestType(1), TestType(2.5), TestType(2.9), TestType(4.2), TestType(5), TestType(6.1);
  const Vector a_z_huge = a_z * huge;

  mpc::PiecewiseThrustFit<TestType> curve;
  REQUIRE(mpc::fitPiecewiseThrust(thrust, a_z, 2, curve) == AttitudeMapStatus::Success);
  const TestType rms = curve.residual_rms;
  CHECK(mpc::fitPiecewiseThrust(thrust, a_z_huge, 2, curve) == AttitudeMapStatus::Success);
  CHECK(std::isfinite(curve.residual_rms));
  CHECK(curve.residual_rms / huge == Approx(rms).epsilon(1e-3));

  Matrix attitudes(6, 3), accelerations(6, 3);
  for (int i = 0; i < 6; ++i) {
    attitudes.row(i) << TestType(0.01) * TestType(i),
        TestType(-0.02) * TestType(i) + TestType(0.003) * TestType(i % 2), TestType(0);
    accelerations.row(i) << TestType(9.81) * attitudes(i, 1), TestType(-9.81) * attitudes(i, 0),
        a_z_huge(i);
  }
  mpc::AffineFit<TestType> affine;
  CHECK(mpc::fitAffine(attitudes, thrust, accelerations, affine) == AttitudeMapStatus::Success);
  CHECK(affine.residual_rms.allFinite());
  accelerations(2, 0) = accelerations(2, 1) = TestType(0.9) * std::numeric_limits<TestType>::max();
  attitudes(2, 2) = TestType(0.7);  // finite, but its rotation into the heading overflows
  CHECK(mpc::fitAffine(attitudes, thrust, accelerations, affine) ==
        AttitudeMapStatus::InvalidInput);

  CHECK(mpc::fitPiecewiseThrust(thrust, a_z.head(5), 2, curve) == AttitudeMapStatus::InvalidInput);
  Vector close(6), steps(6);
  const TestType one = TestType(1);
  const TestType next = std::nextafter(one, TestType(2));
  close << one, one, one, next, next, next;
  steps << 1, 1, 1, 2, 2, 2;
  CHECK(mpc::fitPiecewiseThrust(close, steps, 3, curve) == AttitudeMapStatus::DegenerateSamples);

  REQUIRE(mpc::fitPiecewiseThrust(thrust, a_z, 3, curve) == AttitudeMapStatus::Success);
  const Vector breakpoints = curve.curve.thrust.head(curve.curve.count);
  CHECK(mpc::fitPiecewiseThrust(thrust, a_z, curve.curve.thrust.head(curve.curve.count), curve) ==
        AttitudeMapStatus::Success);
  REQUIRE(curve.curve.count == breakpoints.size());
  CHECK(curve.curve.thrust.head(curve.curve.count) == breakpoints);
}

TEST_CASE("quaternion helper matches Eigen's AngleAxis product", "[attitude_map]") {
  std::mt19937 rng(4u);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 100; ++i) {
    const double r = u(rng), p = u(rng), y = u(rng);
    const Eigen::Quaterniond expected = Eigen::AngleAxisd(y, Eigen::Vector3d::UnitZ()) *
                                        Eigen::AngleAxisd(p, Eigen::Vector3d::UnitY()) *
                                        Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX());
    CHECK(mpc::detail::quaternionFromZyx(r, p, y).angularDistance(expected) < 1e-12);
    CHECK((mpc::detail::bodyZInWorld(r, p, y) - bodyZ(r, p, y)).norm() < 1e-12);
  }
}

TEST_CASE("NED/FRD conversion: Euler angles are the canonical triple of the attitude",
          "[attitude_map][ned]") {
  // A command not from the map may pitch beyond ±pi/2; its NED triple was a valid but
  // non-canonical one (pitch -2 for a command pitch of 2, found by a review).
  const mpc::AttitudeThrustMap<double> map;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-3.1, 3.1);
  for (int i = 0; i < 2000; ++i) {
    mpc::AttitudeCommand<double> command;
    command.roll = angle(rng);
    command.pitch = angle(rng);
    command.yaw = angle(rng);
    command.thrust = 5.0;
    for (const auto world : {mpc::WorldFrame::EastNorthUp, mpc::WorldFrame::NorthWestUp}) {
      mpc::NedFrdSetpoint<double> ned;
      REQUIRE(mpc::toNedFrd(map, command, ned, world) == AttitudeMapStatus::Success);
      INFO("command " << command.roll << " " << command.pitch << " " << command.yaw);
      CHECK(std::abs(ned.pitch) <= kPi / 2);
      CHECK(ned.roll > -kPi);
      CHECK(ned.yaw > -kPi);
      const Eigen::Matrix3d from_angles = rotZ(ned.yaw) * rotY(ned.pitch) * rotX(ned.roll);
      CHECK((from_angles - ned.attitude.toRotationMatrix()).cwiseAbs().maxCoeff() < 1e-12);
    }
  }
}

TEST_CASE("NED/FRD conversion", "[attitude_map][ned]") {
  const auto s = testSettings();
  const mpc::AttitudeThrustMap<double> map(s);
  // Independent frame changes: ENU -> NED swaps x and y and flips z; NWU -> NED flips y and z;
  // FRD -> FLU flips y and z.
  Eigen::Matrix3d enu_to_ned, nwu_to_ned, frd_to_flu;
  enu_to_ned << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  nwu_to_ned << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  frd_to_flu << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  mpc::AttitudeCommand<double> cmd;
  mpc::NedFrdSetpoint<double> ned;

  SECTION("hover") {
    REQUIRE(map.exact(Eigen::Vector3d::Zero(), cmd) == AttitudeMapStatus::Success);
    REQUIRE(mpc::toNedFrd(map, cmd, ned, mpc::WorldFrame::NorthWestUp) ==
            AttitudeMapStatus::Success);
    // expected: identity quaternion, because a level NWU vehicle facing north is level in NED.
    CHECK(ned.attitude.angularDistance(Eigen::Quaterniond::Identity()) < 1e-12);
    CHECK(ned.attitude.w() > 0.0);
    // expected: negative body-z thrust of m g, because FRD z points down and thrust pushes up.
    CHECK(ned.thrust_body_z == Approx(-s.mass * kG));
    CHECK(ned.thrust_normalised == Approx(s.hover_thrust_normalised));
    CHECK(ned.thrust_body_normalised.isApprox(Eigen::Vector3d(0, 0, -s.hover_thrust_normalised)));
    REQUIRE(mpc::toNedFrd(map, cmd, ned) == AttitudeMapStatus::Success);  // EastNorthUp default
    // expected: only a +90 deg NED yaw, because ENU yaw 0 faces east.
    const Eigen::Quaterniond east(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()));
    CHECK(ned.attitude.angularDistance(east) < 1e-12);
    CHECK(ned.roll == 0.0);
    CHECK(ned.pitch == 0.0);
    CHECK(ned.yaw == Approx(kPi / 2));
  }
  SECTION("pure pitch (forward acceleration)") {
    REQUIRE(map.exact(Eigen::Vector3d(3.0, 0, 0), cmd) == AttitudeMapStatus::Success);
    REQUIRE(mpc::toNedFrd(map, cmd, ned, mpc::WorldFrame::NorthWestUp) ==
            AttitudeMapStatus::Success);
    // expected: NED pitch = -theta (nose down), because accelerating forward tips the nose down
    // and FRD pitch is positive nose up.
    CHECK(ned.pitch == Approx(-std::atan(3.0 / kG)));
    CHECK(ned.roll == Approx(0).margin(1e-15));
    CHECK(ned.yaw == Approx(0).margin(1e-15));
    // expected: thrust direction (body -z in FRD) along the NED image of the ENU thrust vector.
    const Eigen::Vector3d thrust_ned = ned.attitude * Eigen::Vector3d(0, 0, ned.thrust_body_z);
    const Eigen::Vector3d t_world = s.mass * Eigen::Vector3d(3.0, 0, kG);
    CHECK((thrust_ned - nwu_to_ned * t_world).norm() < 1e-9);
  }
  SECTION("random commands against independent rotation matrices") {
    const unsigned seed = GENERATE(8u, 9u);
    CAPTURE(seed);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-2.0, 2.0), yaw(-kPi, kPi);
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d a = draw3(u, rng);
      REQUIRE(map.exact(a, cmd, yaw(rng)) == AttitudeMapStatus::Success);
      const Eigen::Matrix3d r_wb = rotZ(cmd.yaw) * rotY(cmd.pitch) * rotX(cmd.roll);
      for (const auto world : {mpc::WorldFrame::EastNorthUp, mpc::WorldFrame::NorthWestUp}) {
        const Eigen::Matrix3d m = world == mpc::WorldFrame::EastNorthUp ? enu_to_ned : nwu_to_ned;
        REQUIRE(mpc::toNedFrd(map, cmd, ned, world) == AttitudeMapStatus::Success);
        const Eigen::Matrix3d expected = m * r_wb * frd_to_flu;
        CHECK((ned.attitude.toRotationMatrix() - expected).norm() < 1e-12);
        // the NED Euler angles describe the same rotation
        const Eigen::Matrix3d from_euler = rotZ(ned.yaw) * rotY(ned.pitch) * rotX(ned.roll);
        CHECK((from_euler - expected).norm() < 1e-12);
        CHECK(ned.attitude.w() >= 0.0);
        CHECK(ned.thrust_body_z == Approx(-cmd.thrust));
        CHECK(ned.thrust_normalised == Approx(cmd.thrust_normalised));
      }
    }
  }
  SECTION("NaN command") {
    cmd.roll = std::numeric_limits<double>::quiet_NaN();
    cmd.yaw = 0.3;
    REQUIRE(mpc::toNedFrd(map, cmd, ned, mpc::WorldFrame::NorthWestUp) ==
            AttitudeMapStatus::InvalidInput);
    // expected: level at the given yaw with hover thrust, the map's usual fallback.
    CHECK(ned.attitude.coeffs().allFinite());
    CHECK(ned.roll == 0.0);
    CHECK(ned.pitch == 0.0);
    CHECK(ned.yaw == Approx(-0.3));
    CHECK(ned.thrust_body_z == Approx(-s.mass * kG));
    CHECK(ned.thrust_normalised == Approx(s.hover_thrust_normalised));
  }
}

#ifdef EIGEN_RUNTIME_NO_MALLOC
// Active when the test target defines EIGEN_RUNTIME_NO_MALLOC for every translation unit
// (defining it in one file only would give Eigen's inline allocator two definitions).
TEST_CASE("per-call functions do not allocate", "[attitude_map][alloc]") {
  const mpc::AttitudeThrustMap<double> map(testSettings());
  auto coefficients = map.smallAngleCoefficients();
  coefficients.thrust_curve.count = 2;
  coefficients.thrust_curve.thrust.head<2>() << 1.0, 30.0;
  coefficients.thrust_curve.acceleration.head<2>() << -9.0, 12.0;
  mpc::AttitudeCommand<double> cmd;
  mpc::NedFrdSetpoint<double> ned;
  Eigen::Vector3d a;
  // expected: no Eigen heap allocation, because only fixed-size types are used per call.
  Eigen::internal::set_is_malloc_allowed(false);
  const auto s1 = map.exact(Eigen::Vector3d(1, 2, 3), cmd, 0.3);
  const auto s2 = map.affine(Eigen::Vector3d(1, 2, 3), coefficients, cmd, 0.3);
  const auto s3 = map.acceleration(cmd, a);
  const auto s4 = mpc::toNedFrd(map, cmd, ned);
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(mpc::succeeded(s1));
  CHECK(mpc::succeeded(s2));
  CHECK(mpc::succeeded(s3));
  CHECK(mpc::succeeded(s4));
}
#endif
