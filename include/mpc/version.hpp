// The library's version. CMakeLists.txt reads the project version from the
// three macros below, so they are the one place it is written.
#pragma once

#define MPC_VERSION_MAJOR 0
#define MPC_VERSION_MINOR 1
#define MPC_VERSION_PATCH 0

#define MPC_DETAIL_STRINGIFY(x) #x
#define MPC_DETAIL_EXPAND_STRING(x) MPC_DETAIL_STRINGIFY(x)

namespace mpc {

/// "MAJOR.MINOR.PATCH", from the macros above.
constexpr const char* version() {
  return MPC_DETAIL_EXPAND_STRING(MPC_VERSION_MAJOR) "." MPC_DETAIL_EXPAND_STRING(
      MPC_VERSION_MINOR) "." MPC_DETAIL_EXPAND_STRING(MPC_VERSION_PATCH);
}

}  // namespace mpc
