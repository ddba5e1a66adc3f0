// The instantiations that tests/compiled_once.hpp declares.
#include "compiled_once.hpp"

namespace mpc {
template class Planner<10, double>;
template class Planner<20, double>;
template class Planner<10, float>;
template class Planner<20, float>;
namespace detail {
template class QpCore<double>;
template class QpCore<float>;
}  // namespace detail
}  // namespace mpc
