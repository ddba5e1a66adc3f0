// Latency of the acceleration -> attitude/thrust maps (paper eq. 22-23) and of their calibration:
// the exact rigid-body map, the affine map (plain and with a piecewise thrust curve), and the
// least-squares fits over a growing number of logged samples.
#include <mpc/attitude_calibration.hpp>
#include <mpc/attitude_thrust_map.hpp>
#include <mpc/ned_frd_setpoint.hpp>

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

namespace {

/// Accelerations drawn once, outside the timed loops, cycling through a mix of unlimited and
/// limited commands so branch prediction does not flatter the limited path.
class MapFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State&) override {
    std::mt19937 rng(1u);
    std::uniform_real_distribution<double> u(-4.0, 4.0), yaw(-3.0, 3.0);
    accelerations_.clear();
    yaws_.clear();
    for (int i = 0; i < 256; ++i) {
      Eigen::Vector3d a;
      a << u(rng), u(rng), u(rng);  // sequenced, unlike constructor arguments
      accelerations_.push_back(a);
      yaws_.push_back(yaw(rng));
    }
    coefficients_ = map_.smallAngleCoefficients();
    curved_ = coefficients_;
    auto& curve = curved_.thrust_curve;
    curve.count = 9;
    for (int j = 0; j < curve.count; ++j) {
      const double t = 2.0 + 2.0 * j;
      curve.thrust(j) = t;
      curve.acceleration(j) = 0.04 * t * t + 0.3 * t - 9.81;
    }
  }

 protected:
  mpc::AttitudeThrustMap<double> map_{};
  mpc::AffineCoefficients<double> coefficients_{};
  mpc::AffineCoefficients<double> curved_{};
  std::vector<Eigen::Vector3d> accelerations_;
  std::vector<double> yaws_;
};

BENCHMARK_F(MapFixture, Exact)(benchmark::State& state) {
  mpc::AttitudeCommand<double> out;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto status = map_.exact(accelerations_[i], out, yaws_[i]);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(out);
    i = (i + 1) & 255u;
  }
}

BENCHMARK_F(MapFixture, Affine)(benchmark::State& state) {
  mpc::AttitudeCommand<double> out;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto status = map_.affine(accelerations_[i], coefficients_, out, yaws_[i]);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(out);
    i = (i + 1) & 255u;
  }
}

BENCHMARK_F(MapFixture, AffinePiecewiseThrust)(benchmark::State& state) {
  mpc::AttitudeCommand<double> out;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto status = map_.affine(accelerations_[i], curved_, out, yaws_[i]);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(out);
    i = (i + 1) & 255u;
  }
}

BENCHMARK_F(MapFixture, ToNedFrd)(benchmark::State& state) {
  mpc::AttitudeCommand<double> cmd;
  map_.exact(accelerations_[0], cmd, yaws_[0]);
  mpc::NedFrdSetpoint<double> out;
  for (auto _ : state) {
    const auto status = mpc::toNedFrd(map_, cmd, out);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(out);
  }
}

/// A synthetic calibration log of state.range(0) samples from the rigid-body model plus noise.
struct Log {
  Eigen::MatrixXd attitudes;
  Eigen::VectorXd thrusts;
  Eigen::MatrixXd accelerations;
};

Log makeLog(int k) {
  std::mt19937 rng(2u);
  std::uniform_real_distribution<double> angle(-0.3, 0.3), yaw(-3.0, 3.0), thrust(2.0, 18.0);
  std::normal_distribution<double> noise(0.0, 0.05);
  Log log{Eigen::MatrixXd(k, 3), Eigen::VectorXd(k), Eigen::MatrixXd(k, 3)};
  for (int i = 0; i < k; ++i) {
    log.attitudes.row(i) << angle(rng), angle(rng), yaw(rng);
    log.thrusts(i) = thrust(rng);
    const Eigen::Vector3d a = mpc::detail::rigidBodyAcceleration(
        log.attitudes(i, 0), log.attitudes(i, 1), log.attitudes(i, 2), log.thrusts(i), 1.0, 9.81);
    Eigen::Vector3d n;
    n << noise(rng), noise(rng), noise(rng);
    log.accelerations.row(i) = (a + n).transpose();
  }
  return log;
}

void FitAffine(benchmark::State& state) {
  const Log log = makeLog(static_cast<int>(state.range(0)));
  mpc::AffineFit<double> fit;
  for (auto _ : state) {
    const auto status = mpc::fitAffine(log.attitudes, log.thrusts, log.accelerations, fit);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(fit);
  }
  state.SetComplexityN(state.range(0));
}
BENCHMARK(FitAffine)->RangeMultiplier(10)->Range(100, 100000)->Complexity(benchmark::oN);

void FitPiecewiseThrust(benchmark::State& state) {
  const Log log = makeLog(static_cast<int>(state.range(0)));
  const Eigen::VectorXd a_z = log.accelerations.col(2);
  mpc::PiecewiseThrustFit<double> fit;
  for (auto _ : state) {
    const auto status = mpc::fitPiecewiseThrust(log.thrusts, a_z, 8, fit);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(fit);
  }
  state.SetComplexityN(state.range(0));
}
BENCHMARK(FitPiecewiseThrust)->RangeMultiplier(10)->Range(100, 100000)->Complexity(benchmark::oN);

}  // namespace

BENCHMARK_MAIN();
