#include <mpc/mpc.hpp>

#include <Eigen/Core>

int main() {
  const Eigen::Vector3d v(1.0, 2.0, 3.0);
  return v.sum() == 6.0 ? 0 : 1;
}
