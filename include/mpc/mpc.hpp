// Umbrella header: the whole mpc library for the control loop. The calibration
// fits of the attitude map allocate and are not included: <mpc/attitude_calibration.hpp>.
#pragma once

#include <mpc/attitude_thrust_map.hpp>
#include <mpc/cost.hpp>
#include <mpc/model.hpp>
#include <mpc/ned_frd_setpoint.hpp>
#include <mpc/obstacles.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/planner.hpp>
#include <mpc/prediction.hpp>
#include <mpc/qp/qp_solver.hpp>
#include <mpc/trajectory.hpp>
#include <mpc/version.hpp>
