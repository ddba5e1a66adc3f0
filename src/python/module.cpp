// The extension module mpc._mpc: the library's statuses, the QP solver, the
// attitude map, the reference trajectory and the paper's scenarios, bound to
// the compiled C++ (the package mpc/__init__.py adds the Planner factory).
#include "bindings.hpp"

#include <mpc/attitude_thrust_map.hpp>
#include <mpc/model.hpp>
#include <mpc/ned_frd_setpoint.hpp>
#include <mpc/obstacles.hpp>
#include <mpc/path_smoothing.hpp>
#include <mpc/planner_config.hpp>
#include <mpc/planner_status.hpp>
#include <mpc/qp/qp_solver.hpp>
#include <mpc/trajectory.hpp>
#include <mpc/version.hpp>

#include "scenario.hpp"

#include <optional>
#include <string>

namespace mpc::python {
namespace {

// Every enum prints as the library's toString() (also mpc.to_string).
template <typename Enum>
py::enum_<Enum> bindNamed(py::module_& m, const char* name) {
  py::enum_<Enum> e(m, name);
  e.attr("__str__") =
      py::cpp_function([](Enum s) { return std::string(toString(s)); }, py::is_method(e));
  m.def("to_string", [](Enum s) { return std::string(toString(s)); });
  return e;
}

// A status also has succeeded().
template <typename Enum>
py::enum_<Enum> bindStatus(py::module_& m, const char* name) {
  py::enum_<Enum> e = bindNamed<Enum>(m, name);
  m.def("succeeded", [](Enum s) { return succeeded(s); });
  return e;
}

void bindStatuses(py::module_& m) {
  bindStatus<QpStatus>(m, "QpStatus")
      .value("NotRun", QpStatus::NotRun)
      .value("Optimal", QpStatus::Optimal)
      .value("Inaccurate", QpStatus::Inaccurate)
      .value("Infeasible", QpStatus::Infeasible)
      .value("IterationLimit", QpStatus::IterationLimit)
      .value("RebuildLimit", QpStatus::RebuildLimit)
      .value("NumericalError", QpStatus::NumericalError)
      .value("InvalidInput", QpStatus::InvalidInput);
  bindStatus<QpSetupStatus>(m, "QpSetupStatus")
      .value("Success", QpSetupStatus::Success)
      .value("InvalidInput", QpSetupStatus::InvalidInput)
      .value("NotPositiveDefinite", QpSetupStatus::NotPositiveDefinite);
  bindStatus<PlannerStatus>(m, "PlannerStatus")
      .value("NotRun", PlannerStatus::NotRun)
      .value("Success", PlannerStatus::Success)
      .value("RefinementBudgetExhausted", PlannerStatus::RefinementBudgetExhausted)
      .value("RowCapacityExceeded", PlannerStatus::RowCapacityExceeded)
      .value("ObstaclesSoftened", PlannerStatus::ObstaclesSoftened)
      .value("ObstacleRowsDropped", PlannerStatus::ObstacleRowsDropped)
      .value("InsideObstacle", PlannerStatus::InsideObstacle)
      .value("PreviousPlanUsed", PlannerStatus::PreviousPlanUsed)
      .value("Braking", PlannerStatus::Braking)
      .value("BudgetExhausted", PlannerStatus::BudgetExhausted)
      .value("InvalidState", PlannerStatus::InvalidState)
      .value("InvalidReference", PlannerStatus::InvalidReference)
      .value("InvalidTime", PlannerStatus::InvalidTime)
      .value("InvalidConfig", PlannerStatus::InvalidConfig);
  bindStatus<PlannerSetupStatus>(m, "PlannerSetupStatus")
      .value("Success", PlannerSetupStatus::Success)
      .value("InvalidConfig", PlannerSetupStatus::InvalidConfig)
      .value("InvalidObstacle", PlannerSetupStatus::InvalidObstacle);
  bindStatus<AttitudeMapStatus>(m, "AttitudeMapStatus")
      .value("NotRun", AttitudeMapStatus::NotRun)
      .value("Success", AttitudeMapStatus::Success)
      .value("Limited", AttitudeMapStatus::Limited)
      .value("InvalidInput", AttitudeMapStatus::InvalidInput)
      .value("InvalidSettings", AttitudeMapStatus::InvalidSettings)
      .value("InvalidCoefficients", AttitudeMapStatus::InvalidCoefficients)
      .value("BelowFreeFall", AttitudeMapStatus::BelowFreeFall)
      .value("TooFewSamples", AttitudeMapStatus::TooFewSamples)
      .value("DegenerateSamples", AttitudeMapStatus::DegenerateSamples)
      .value("NotMonotone", AttitudeMapStatus::NotMonotone);
  bindNamed<Fallback>(m, "Fallback")
      .value("None_", Fallback::None)
      .value("SoftRows", Fallback::SoftRows)
      .value("DroppedRows", Fallback::DroppedRows)
      .value("PreviousPlan", Fallback::PreviousPlan)
      .value("Braking", Fallback::Braking);
  bindNamed<ConfigIssue>(m, "ConfigIssue")
      .value("None_", ConfigIssue::None)
      .value("SamplingTime", ConfigIssue::SamplingTime)
      .value("TrackingWeight", ConfigIssue::TrackingWeight)
      .value("InputWeight", ConfigIssue::InputWeight)
      .value("InputChangeWeight", ConfigIssue::InputChangeWeight)
      .value("InputBounds", ConfigIssue::InputBounds)
      .value("ApsThreshold", ConfigIssue::ApsThreshold)
      .value("ActivationMargin", ConfigIssue::ActivationMargin)
      .value("Fallbacks", ConfigIssue::Fallbacks)
      .value("Budget", ConfigIssue::Budget)
      .value("Hessian", ConfigIssue::Hessian)
      .value("Option", ConfigIssue::Option);
  bindNamed<InfeasibleRows>(m, "InfeasibleRows")
      .value("Soften", InfeasibleRows::Soften)
      .value("Drop", InfeasibleRows::Drop);
  bindNamed<ObstacleRowPolicy>(m, "ObstacleRowPolicy")
      .value("FirstCollision", ObstacleRowPolicy::FirstCollision)
      .value("EveryCollision", ObstacleRowPolicy::EveryCollision);
  bindNamed<SmoothingMode>(m, "SmoothingMode")
      .value("Asynchronous", SmoothingMode::Asynchronous)
      .value("Continuous", SmoothingMode::Continuous);
  py::enum_<WorldFrame>(m, "WorldFrame")
      .value("EastNorthUp", WorldFrame::EastNorthUp)
      .value("NorthWestUp", WorldFrame::NorthWestUp);
}

template <typename Scalar>
void bindQpTypes(py::module_& m, const std::string& suffix) {
  using Settings = QpSettings<Scalar>;
  py::class_<Settings>(m, ("QpSettings" + suffix).c_str(), "mpc::QpSettings (QpStatus: the tests)")
      .def(py::init<>())
      .def_readwrite("max_iterations", &Settings::max_iterations)
      .def_readwrite("max_rebuilds", &Settings::max_rebuilds)
      .def_readwrite("refinement_steps", &Settings::refinement_steps)
      .def_readwrite("primal_tolerance", &Settings::primal_tolerance)
      .def_readwrite("dual_tolerance", &Settings::dual_tolerance)
      .def_readwrite("inaccurate_ratio", &Settings::inaccurate_ratio)
      .def_readwrite("pivot_tolerance", &Settings::pivot_tolerance)
      .def_readwrite("max_condition", &Settings::max_condition);
  using Info = QpInfo<Scalar>;
  py::class_<Info>(m, ("QpInfo" + suffix).c_str(), "mpc::QpInfo: what one solve did")
      .def_readonly("status", &Info::status)
      .def_readonly("iterations", &Info::iterations)
      .def_readonly("rebuilds", &Info::rebuilds)
      .def_readonly("refinements", &Info::refinements)
      .def_readonly("active_constraints", &Info::active_constraints)
      .def_readonly("objective", &Info::objective)
      .def_readonly("primal_residual", &Info::primal_residual)
      .def_readonly("dual_residual", &Info::dual_residual)
      .def_readonly("tolerance_ratio", &Info::tolerance_ratio)
      .def_readonly("warm_started", &Info::warm_started);
}

template <typename Scalar>
void bindQpSolver(py::module_& m, const std::string& name) {
  using Solver = QpSolver<Scalar>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Rows = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using Array = Numbers<Scalar>;
  const auto vector = [](const Array& a, Eigen::Index size, const char* message) {
    if (!isVector(a) || a.size() != size) throw py::value_error(message);
    return Eigen::Map<const Vector>(a.data(), size);
  };
  const auto matrix = [](const Array& a, Eigen::Index rows, Eigen::Index cols,
                         const char* message) {
    if (a.ndim() != 2 || a.shape(0) != rows || a.shape(1) != cols) throw py::value_error(message);
    return Eigen::Map<const Rows>(a.data(), rows, cols);
  };
  py::class_<Solver>(m, name.c_str(), "mpc::QpSolver with run-time sizes (qp_solver.hpp)")
      .def(py::init([](int num_vars, int max_rows) {
             if (num_vars < 1 || max_rows < 0) {
               throw py::value_error("num_vars must be >= 1 and max_rows >= 0");
             }
             return std::make_unique<Solver>(num_vars, max_rows);
           }),
           py::arg("num_vars"), py::arg("max_rows") = 0)
      .def_readwrite("settings", &Solver::settings)
      .def(
          "set_hessian",
          [matrix](Solver& s, const Array& h) {
            return s.setHessian(
                matrix(h, s.numVars(), s.numVars(), "H must be num_vars × num_vars"));
          },
          py::arg("H"), "Factors H once; returns a QpSetupStatus.")
      .def(
          "solve",
          [vector, matrix](Solver& s, const Array& f_in, const Array& lb_in, const Array& ub_in,
                           std::optional<Array> a_in, std::optional<Array> la_in,
                           std::optional<Array> ua_in) {
            const int n = s.numVars();
            const char* sizes = "f, lb and ub must have num_vars entries";
            const auto f = vector(f_in, n, sizes);
            const auto lb = vector(lb_in, n, sizes);
            const auto ub = vector(ub_in, n, sizes);
            const bool rows = a_in.has_value();
            if (rows != la_in.has_value() || rows != ua_in.has_value()) {
              throw py::value_error("give A, lA and uA together");
            }
            if (!rows) {
              py::gil_scoped_release release;
              return s.solve(f, lb, ub);
            }
            const char* shapes = "A must be m × num_vars with m <= max_rows, lA and uA m";
            const Eigen::Index m = a_in->ndim() == 2 ? a_in->shape(0) : -1;
            if (m > s.maxRows()) throw py::value_error(shapes);
            const auto a = matrix(*a_in, m, n, shapes);
            const auto la = vector(*la_in, m, shapes);
            const auto ua = vector(*ua_in, m, shapes);
            py::gil_scoped_release release;
            return s.solve(f, lb, ub, a, la, ua);
          },
          py::arg("f"), py::arg("lb"), py::arg("ub"), py::arg("A") = py::none(),
          py::arg("lA") = py::none(), py::arg("uA") = py::none(),
          "Minimises ½xᵀHx + fᵀx s.t. lb ≤ x ≤ ub, lA ≤ Ax ≤ uA; returns a QpStatus.")
      .def(
          "set_warm_start",
          [](Solver& s, const py::array& active) {
            // Sides are −1, 0, 1 (QpSide): refuse anything else, never wrap it.
            const char kind = active.dtype().kind();
            if (active.ndim() != 1 || (kind != 'i' && kind != 'u' && kind != 'b')) {
              throw py::type_error("active must be a 1-D integer array of sides -1, 0, 1");
            }
            using Sides = Eigen::Matrix<long long, Eigen::Dynamic, 1>;
            using Unsigned = Eigen::Matrix<unsigned long long, Eigen::Dynamic, 1>;
            // Unsigned values beyond long long's range would wrap to negative sides.
            if (kind == 'u' && (active.cast<Unsigned>().array() > 1ULL).any()) {
              throw py::value_error("active sides must be -1, 0 or 1");
            }
            const Sides sides = kind == 'u' ? Sides(active.cast<Unsigned>().cast<long long>())
                                            : active.cast<Sides>();
            if ((sides.array() < -1).any() || (sides.array() > 1).any()) {
              throw py::value_error("active sides must be -1, 0 or 1");
            }
            const Eigen::Matrix<signed char, Eigen::Dynamic, 1> narrow = sides.cast<signed char>();
            return s.setWarmStart(narrow);
          },
          py::arg("active"))
      .def_property_readonly("solution", [](const Solver& s) { return Vector(s.solution()); })
      .def_property_readonly("bound_multipliers",
                             [](const Solver& s) { return Vector(s.boundMultipliers()); })
      .def_property_readonly("row_multipliers",
                             [](const Solver& s) { return Vector(s.rowMultipliers()); })
      .def_property_readonly("active_set",
                             [](const Solver& s) {
                               return Eigen::Matrix<signed char, Eigen::Dynamic, 1>(s.activeSet());
                             })
      .def_property_readonly("info", [](const Solver& s) { return s.info(); })
      .def_property_readonly("num_vars", &Solver::numVars)
      .def_property_readonly("max_rows", &Solver::maxRows);
}

void bindAttitude(py::module_& m) {
  using Map = AttitudeThrustMap<double>;
  using Command = AttitudeCommand<double>;
  using Coefficients = AffineCoefficients<double>;
  const auto quaternion = [](const Eigen::Quaterniond& q) {
    return Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
  };
  py::class_<Command>(m, "AttitudeCommand", "roll, pitch, yaw (rad) and thrust (N), world FLU")
      .def(py::init<>())
      .def_readwrite("roll", &Command::roll)
      .def_readwrite("pitch", &Command::pitch)
      .def_readwrite("yaw", &Command::yaw)
      .def_readwrite("thrust", &Command::thrust)
      .def_readonly("thrust_normalised", &Command::thrust_normalised)
      .def_property_readonly(
          "attitude", [quaternion](const Command& c) { return quaternion(c.attitude); },
          "quaternion [w, x, y, z], body FLU -> world")
      .def_readonly("limited", &Command::limited);
  using Ned = NedFrdSetpoint<double>;
  py::class_<Ned>(m, "NedFrdSetpoint", "the command in PX4 / MAVLink conventions")
      .def_property_readonly("attitude",
                             [quaternion](const Ned& s) { return quaternion(s.attitude); })
      .def_readonly("roll", &Ned::roll)
      .def_readonly("pitch", &Ned::pitch)
      .def_readonly("yaw", &Ned::yaw)
      .def_readonly("thrust_body_z", &Ned::thrust_body_z)
      .def_readonly("thrust_normalised", &Ned::thrust_normalised)
      .def_readonly("thrust_body_normalised", &Ned::thrust_body_normalised);
  py::class_<Coefficients>(m, "AffineCoefficients", "the paper's eq. 23, per axis")
      .def(py::init<>())
      .def_readwrite("m_x", &Coefficients::m_x)
      .def_readwrite("m_y", &Coefficients::m_y)
      .def_readwrite("m_z", &Coefficients::m_z)
      .def_readwrite("c_x", &Coefficients::c_x)
      .def_readwrite("c_y", &Coefficients::c_y)
      .def_readwrite("c_z", &Coefficients::c_z);
  py::class_<Map>(m, "AttitudeThrustMap", "acceleration -> roll, pitch, yaw, thrust (eq. 22-23)")
      .def(py::init([](double mass, double gravity, double hover_thrust_normalised, double max_tilt,
                       double min_thrust, double max_thrust) {
             AttitudeThrustMapSettings<double> s;
             s.mass = mass;
             s.gravity = gravity;
             s.hover_thrust_normalised = hover_thrust_normalised;
             s.max_tilt = max_tilt;
             s.min_thrust = min_thrust;
             s.max_thrust = max_thrust;
             return Map(s);
           }),
           py::arg("mass") = 1.0, py::arg("gravity") = 9.81,
           py::arg("hover_thrust_normalised") = 0.5,
           py::arg("max_tilt") = AttitudeThrustMapSettings<double>{}.max_tilt,
           py::arg("min_thrust") = 1.0, py::arg("max_thrust") = 19.62)
      .def_property_readonly("setup_status", &Map::setupStatus)
      .def(
          "exact",
          [](const Map& map, const Numbers<double>& a, double yaw) {
            Command out;
            const AttitudeMapStatus status = map.exact(fixedVector<3>(a, "acceleration"), out, yaw);
            return py::make_tuple(status, out);
          },
          py::arg("acceleration"), py::arg("yaw") = 0.0, "-> (AttitudeMapStatus, AttitudeCommand)")
      .def(
          "affine",
          [](const Map& map, const Numbers<double>& a, const Coefficients& c, double yaw) {
            Command out;
            const AttitudeMapStatus status =
                map.affine(fixedVector<3>(a, "acceleration"), c, out, yaw);
            return py::make_tuple(status, out);
          },
          py::arg("acceleration"), py::arg("coefficients"), py::arg("yaw") = 0.0)
      .def(
          "acceleration",
          [](const Map& map, const Command& c) {
            Eigen::Vector3d out;
            const AttitudeMapStatus status = map.acceleration(c, out);
            return py::make_tuple(status, out);
          },
          py::arg("command"))
      .def(
          "to_ned_frd",
          [](const Map& map, const Command& c, WorldFrame world) {
            Ned out;
            const AttitudeMapStatus status = toNedFrd(map, c, out, world);
            return py::make_tuple(status, out);
          },
          py::arg("command"), py::arg("world") = WorldFrame::EastNorthUp)
      .def("small_angle_coefficients", &Map::smallAngleCoefficients)
      .def("hover", &Map::hover, py::arg("yaw") = 0.0);
}

void bindTrajectoryAndModel(py::module_& m) {
  using L = Lemniscate<double>;
  py::class_<L>(m, "Lemniscate", "the paper's reference: lemniscate of Bernoulli")
      .def(py::init([](double focus_distance, double period, double height,
                       const Numbers<double>& centre) {
             L l;
             l.focus_distance = focus_distance;
             l.period = period;
             l.height = height;
             l.centre = fixedVector<3>(centre, "centre");
             return l;
           }),
           py::arg("focus_distance") = 1.0, py::arg("period") = 20.0, py::arg("height") = 0.75,
           py::arg("centre") = Eigen::Vector3d::Zero())
      .def(
          "__call__", [](const L& l, double t) { return Eigen::Vector3d(l(t)); }, py::arg("t"));
  m.def(
      "sample_horizon",
      [](const L& l, double t, double h, int n) {
        if (n < 1) throw py::value_error("n must be >= 1");
        Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor> out(3, n);  // C order
        sampleHorizon(l, t, h, out);
        return out;
      },
      py::arg("trajectory"), py::arg("t"), py::arg("h"), py::arg("n"),
      "3×n: column j is the reference at t + (j+1)h");
  m.def(
      "step_model",
      [](const Numbers<double>& x, const Numbers<double>& u, double h) {
        return Eigen::Matrix<double, 6, 1>(
            stepModel<double>(fixedVector<6>(x, "x"), fixedVector<3>(u, "u"), h));
      },
      py::arg("x"), py::arg("u"), py::arg("h"), "x[k+1] = A x[k] + B u[k] (eq. 1)");
  using O = Obstacle<double>;
  py::class_<O>(m, "Obstacle", "a safety sphere, optionally moving")
      .def(py::init([](const Numbers<double>& centre, double radius,
                       const Numbers<double>& velocity, std::optional<double> time) {
             O o;
             o.centre = fixedVector<3>(centre, "centre");
             o.radius = radius;
             o.velocity = fixedVector<3>(velocity, "velocity");
             o.time = time;
             return o;
           }),
           py::arg("centre"), py::arg("radius") = 0.25,
           py::arg("velocity") = Eigen::Vector3d::Zero(), py::arg("time") = py::none())
      .def_property(
          "centre", [](O& o) -> Eigen::Vector3d& { return o.centre; },
          [](O& o, const Numbers<double>& v) { o.centre = fixedVector<3>(v, "centre"); })
      .def_readwrite("radius", &O::radius)
      .def_property(
          "velocity", [](O& o) -> Eigen::Vector3d& { return o.velocity; },
          [](O& o, const Numbers<double>& v) { o.velocity = fixedVector<3>(v, "velocity"); })
      .def_readwrite("time", &O::time);
}

// The C++ harness (src/): the paper's scenarios and their closed-loop runs,
// so Python runs can be checked against the same experiment in C++.
void bindScenarios(py::module_& m) {
  py::module_ sim = m.def_submodule("sim", "the paper's scenarios (src/scenario.hpp)");
  sim.def("scenario_names", &sim::scenarioNames);
  sim.def("scenario", [](const std::string& name) {
    const auto s = sim::makeScenario(name);
    if (!s) throw py::value_error("unknown scenario '" + name + "'");
    py::dict d;
    d["name"] = s->name;
    d["steps"] = s->steps;
    d["sampling_time"] = s->sampling_time;
    d["start"] = s->start;
    d["obstacles"] = s->obstacles;
    py::list disturbances;
    for (const auto& x : s->disturbances)
      disturbances.append(py::make_tuple(x.step, x.acceleration));
    d["disturbances"] = disturbances;
    d["position_noise"] = s->position_noise;
    d["velocity_noise"] = s->velocity_noise;
    d["smoothing"] = s->smoothing;
    return d;
  });
  sim.def(
      "run",
      [](const std::string& name, int horizon, const std::string& preset) {
        const auto s = sim::makeScenario(name);
        if (!s) throw py::value_error("unknown scenario '" + name + "'");
        if (preset != "default" && preset != "paper") {
          throw py::value_error("preset must be 'default' or 'paper', not '" + preset + "'");
        }
        sim::RunOptions options;
        options.horizon = horizon;
        options.preset = preset == "paper" ? sim::Preset::Paper : sim::Preset::Default;
        std::vector<sim::RunResult> runs;
        {
          py::gil_scoped_release release;
          runs = sim::runScenario(*s, options);
        }
        py::list out;
        for (const auto& run : runs) {
          if (!run.error.empty()) throw py::value_error(run.error);
          const auto k = static_cast<Eigen::Index>(run.steps.size());
          Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> states(k, 6);
          Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> commands(k, 3);
          py::list statuses;
          std::vector<double> solve_us;
          for (Eigen::Index i = 0; i < k; ++i) {
            solve_us.push_back(run.steps[static_cast<std::size_t>(i)].solve_us);
            states.row(i) = run.steps[static_cast<std::size_t>(i)].true_state.transpose();
            commands.row(i) = run.steps[static_cast<std::size_t>(i)].command.transpose();
            statuses.append(run.steps[static_cast<std::size_t>(i)].status);
          }
          py::dict metrics;
          metrics["rmse"] = run.metrics.rmse;
          metrics["rmse_after_takeoff"] = run.metrics.rmse_after_takeoff;
          metrics["max_error"] = run.metrics.max_error;
          metrics["min_obstacle_distance"] = run.metrics.min_obstacle_distance;
          metrics["jerk_sum"] = run.metrics.jerk_sum;
          metrics["aps_resets"] = run.metrics.aps_resets;
          metrics["obstacle_steps"] = run.metrics.obstacle_steps;
          metrics["fallbacks"] = run.metrics.fallbacks;
          py::dict d;
          d["label"] = run.label;
          d["true_states"] = states;
          d["commands"] = commands;
          d["statuses"] = statuses;
          d["solve_us"] = solve_us;
          d["metrics"] = metrics;
          out.append(d);
        }
        return out;
      },
      py::arg("name"), py::arg("horizon") = 20, py::arg("preset") = "default",
      "The scenario in closed loop in C++ (linear plant): per run its label, true states "
      "(K×6, at kh), commands (K×3), statuses, each step's time in µs (solve_us) and metrics.");
}

}  // namespace
}  // namespace mpc::python

PYBIND11_MODULE(_mpc, m) {
  using namespace mpc::python;
  m.doc() = "mpc: model predictive control of quadcopters (the compiled C++ library)";
  m.attr("__version__") = mpc::version();
  bindStatuses(m);
  bindQpTypes<double>(m, "");
  bindQpTypes<float>(m, "Float");
  bindQpSolver<double>(m, "QpSolverDouble");
  bindQpSolver<float>(m, "QpSolverFloat");
  bindAttitude(m);
  bindTrajectoryAndModel(m);
  bindScenarios(m);
  bindPlannersDouble(m);
  bindPlannersFloat(m);
}
