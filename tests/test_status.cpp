// One status convention across the library: every status enum has a
// toString() that names each value (distinct, never "unknown") and a
// succeeded() that is true exactly for the values whose output is the answer.
#include <mpc/attitude_thrust_map.hpp>
#include <mpc/planner_status.hpp>
#include <mpc/qp/qp_types.hpp>
#include <mpc/version.hpp>

#include <catch2/catch.hpp>

#include <set>
#include <string>

namespace {

// Every value of an enum whose values are 0 … count − 1 (no explicit values:
// the convention) has its own name; one past the last is "unknown".
template <typename Enum>
void checkNames(int count) {
  std::set<std::string> names;
  for (int i = 0; i < count; ++i) {
    const std::string name = mpc::toString(static_cast<Enum>(i));
    INFO(i << ": " << name);
    CHECK(name != "unknown");
    CHECK(names.insert(name).second);
  }
  CHECK(std::string(mpc::toString(static_cast<Enum>(count))) == "unknown");
}

// A status enum: named values, and succeeded() for exactly `succeeding`.
template <typename Status>
void checkConvention(int count, const std::set<Status>& succeeding) {
  checkNames<Status>(count);
  for (int i = 0; i < count; ++i) {
    const auto status = static_cast<Status>(i);
    INFO(mpc::toString(status));
    CHECK(mpc::succeeded(status) == (succeeding.count(status) == 1));
  }
}

}  // namespace

TEST_CASE("status: every enum names its values and says which succeeded", "[status]") {
  using mpc::AttitudeMapStatus;
  using mpc::PlannerSetupStatus;
  using mpc::PlannerStatus;
  using mpc::QpSetupStatus;
  using mpc::QpStatus;
  checkConvention<QpStatus>(static_cast<int>(QpStatus::InvalidInput) + 1, {QpStatus::Optimal});
  checkConvention<QpSetupStatus>(static_cast<int>(QpSetupStatus::NotPositiveDefinite) + 1,
                                 {QpSetupStatus::Success});
  checkConvention<PlannerStatus>(static_cast<int>(PlannerStatus::InvalidConfig) + 1,
                                 {PlannerStatus::Success});
  checkConvention<PlannerSetupStatus>(static_cast<int>(PlannerSetupStatus::InvalidObstacle) + 1,
                                      {PlannerSetupStatus::Success});
  checkConvention<AttitudeMapStatus>(static_cast<int>(AttitudeMapStatus::NotMonotone) + 1,
                                     {AttitudeMapStatus::Success, AttitudeMapStatus::Limited});
  checkNames<mpc::Fallback>(static_cast<int>(mpc::Fallback::Braking) + 1);
  checkNames<mpc::ConfigIssue>(static_cast<int>(mpc::ConfigIssue::Option) + 1);
}

TEST_CASE("status: the version header spells the project's version", "[status]") {
  CHECK(std::string(mpc::version()) == MPC_PROJECT_VERSION);
  CHECK(std::string(mpc::version()) == std::to_string(MPC_VERSION_MAJOR) + "." +
                                           std::to_string(MPC_VERSION_MINOR) + "." +
                                           std::to_string(MPC_VERSION_PATCH));
}
