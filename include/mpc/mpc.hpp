// Umbrella header: the whole mpc library.
#pragma once

#include <mpc/attitude_thrust_map.hpp>
#include <mpc/cost.hpp>
#include <mpc/model.hpp>
#include <mpc/obstacles.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/planner.hpp>
#include <mpc/prediction.hpp>
#include <mpc/qp/qp_solver.hpp>
#include <mpc/trajectory.hpp>
