# The QP solver is usable alone: <mpc/qp/qp_solver.hpp> compiles with only
# include/mpc/qp/ (copied to a directory of its own) and Eigen on the include
# path. Run by CTest (headers.qp_standalone) with
#   -DSOURCE=<include/mpc/qp> -DWORK=<scratch dir> -DCXX=<compiler> -DEIGEN=<Eigen include dir>
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}/mpc")
file(COPY "${SOURCE}" DESTINATION "${WORK}/mpc")
file(WRITE "${WORK}/use.cpp" [=[
#include <mpc/qp/qp_solver.hpp>

#include <Eigen/Core>

int main() {
  mpc::QpSolver<double, 2, 1> solver;
  if (solver.setHessian(Eigen::Matrix2d::Identity()) != mpc::QpSetupStatus::Success) return 1;
  const Eigen::Vector2d f(-1.0, -1.0);
  const Eigen::Vector2d lower = Eigen::Vector2d::Constant(-10.0);
  const Eigen::Vector2d upper = Eigen::Vector2d::Constant(10.0);
  const Eigen::Matrix<double, 1, 2> rows(1.0, 1.0);
  const Eigen::Matrix<double, 1, 1> row_lower(-1.0);
  const Eigen::Matrix<double, 1, 1> row_upper(1.0);
  // min ½‖x‖² − x₁ − x₂ with x₁ + x₂ ≤ 1: x = (½, ½).
  if (solver.solve(f, lower, upper, rows, row_lower, row_upper) != mpc::QpStatus::Optimal) return 2;
  return (solver.solution() - Eigen::Vector2d(0.5, 0.5)).norm() < 1e-12 ? 0 : 3;
}
]=])
execute_process(
  COMMAND "${CXX}" -std=c++17 -Wall -Wextra -Wpedantic -Werror -fno-exceptions -fno-rtti
          -I "${WORK}" -isystem "${EIGEN}" "${WORK}/use.cpp" -o "${WORK}/use"
  RESULT_VARIABLE compiled)
if(NOT compiled EQUAL 0)
  message(FATAL_ERROR "<mpc/qp/qp_solver.hpp> does not compile with only include/mpc/qp/")
endif()
execute_process(COMMAND "${WORK}/use" RESULT_VARIABLE ran)
if(NOT ran EQUAL 0)
  message(FATAL_ERROR "the standalone solver gave a wrong answer (${ran})")
endif()
message(STATUS "the QP solver builds and solves with only include/mpc/qp/")
