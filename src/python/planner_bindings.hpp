// mpc.Planner for Python: one class per compiled horizon and scalar, each
// wrapping mpc::Planner<N, Scalar> itself (no second implementation). The
// configuration travels as keyword arguments with the C++ field names.
#pragma once

#include "bindings.hpp"

#include <mpc/planner.hpp>

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace mpc::python {

template <typename Scalar>
using Vector3 = Eigen::Matrix<Scalar, 3, 1>;

/// Sets one field of the configuration from a Python value; false for an
/// unknown name. QP settings come as `qp={...}` with QpSettings' names.
template <typename Scalar>
bool setConfigField(PlannerConfig<Scalar>& c, const std::string& name, py::handle value) {
  const auto vec = [&](Vector3<Scalar>& field) { field = value.cast<Vector3<Scalar>>(); };
  const auto num = [&](Scalar& field) { field = value.cast<Scalar>(); };
  if (name == "sampling_time")
    num(c.sampling_time);
  else if (name == "tracking_weight")
    vec(c.tracking_weight);
  else if (name == "input_weight")
    vec(c.input_weight);
  else if (name == "input_change_weight")
    vec(c.input_change_weight);
  else if (name == "input_lower")
    vec(c.input_lower);
  else if (name == "input_upper")
    vec(c.input_upper);
  else if (name == "row_policy")
    c.row_policy = value.cast<ObstacleRowPolicy>();
  else if (name == "activation_margin")
    num(c.activation_margin);
  else if (name == "max_refinements")
    c.max_refinements = value.cast<int>();
  else if (name == "rows_at_first_step")
    c.rows_at_first_step = value.cast<bool>();
  else if (name == "extrapolate_last_sample")
    c.extrapolate_last_sample = value.cast<bool>();
  else if (name == "infeasible_rows")
    c.infeasible_rows = value.cast<InfeasibleRows>();
  else if (name == "continuous_clearance")
    c.continuous_clearance = value.cast<bool>();
  else if (name == "smoothing")
    c.smoothing = value.cast<SmoothingMode>();
  else if (name == "aps_threshold")
    num(c.aps_threshold);
  else if (name == "aps_measured_near_obstacles")
    c.aps_measured_near_obstacles = value.cast<bool>();
  else if (name == "slack_penalty")
    num(c.slack_penalty);
  else if (name == "slack_weight")
    num(c.slack_weight);
  else if (name == "braking_time")
    num(c.braking_time);
  else if (name == "max_plan_reuse")
    c.max_plan_reuse = value.cast<int>();
  else if (name == "active_set_budget")
    c.active_set_budget = value.cast<int>();
  else if (name == "qp")
    c.qp = value.cast<QpSettings<Scalar>>();
  else
    return false;
  return true;
}

template <typename Scalar>
py::dict configToDict(const PlannerConfig<Scalar>& c) {
  py::dict d;
  d["sampling_time"] = c.sampling_time;
  d["tracking_weight"] = c.tracking_weight;
  d["input_weight"] = c.input_weight;
  d["input_change_weight"] = c.input_change_weight;
  d["input_lower"] = c.input_lower;
  d["input_upper"] = c.input_upper;
  d["row_policy"] = c.row_policy;
  d["activation_margin"] = c.activation_margin;
  d["max_refinements"] = c.max_refinements;
  d["rows_at_first_step"] = c.rows_at_first_step;
  d["extrapolate_last_sample"] = c.extrapolate_last_sample;
  d["infeasible_rows"] = c.infeasible_rows;
  d["continuous_clearance"] = c.continuous_clearance;
  d["smoothing"] = c.smoothing;
  d["aps_threshold"] = c.aps_threshold;
  d["aps_measured_near_obstacles"] = c.aps_measured_near_obstacles;
  d["slack_penalty"] = c.slack_penalty;
  d["slack_weight"] = c.slack_weight;
  d["braking_time"] = c.braking_time;
  d["max_plan_reuse"] = c.max_plan_reuse;
  d["active_set_budget"] = c.active_set_budget;
  d["qp"] = c.qp;
  return d;
}

/// The configuration from a preset name and keyword overrides.
template <typename Scalar>
PlannerConfig<Scalar> makeConfig(const std::string& preset, const py::kwargs& overrides) {
  PlannerConfig<Scalar> c;
  if (preset == "paper") {
    c = PlannerConfig<Scalar>::paper();
  } else if (preset != "default") {
    throw py::value_error("preset must be 'default' or 'paper', not '" + preset + "'");
  }
  for (const auto& [key, value] : overrides) {
    const std::string name = py::cast<std::string>(key);
    bool known = false;
    try {
      known = setConfigField(c, name, value);
    } catch (const py::cast_error&) {
      throw py::type_error("PlannerConfig field '" + name + "': wrong type or shape (" +
                           std::string(py::str(py::type::handle_of(value))) + ")");
    }
    if (!known) throw py::type_error("unknown PlannerConfig field '" + name + "'");
  }
  return c;
}

/// A planner and the Python view of its last result.
template <int N, typename Scalar>
class PyPlanner {
 public:
  using Planner = mpc::Planner<N, Scalar>;

  explicit PyPlanner(const PlannerConfig<Scalar>& config)
      : planner_(std::make_unique<Planner>(config)) {}

  Planner& get() { return *planner_; }

 private:
  std::unique_ptr<Planner> planner_;  // large: kept off the Python object
};

/// The last step's result, read in place: the planner (owner) stays alive
/// while a view exists, and every array is a read-only view of its memory.
template <int N, typename Scalar>
struct ResultView {
  py::object owner;
  const StepResult<Scalar, N, defaultMaxRows(N)>* result;
};

template <typename Scalar>
Obstacle<Scalar> toObstacle(const Obstacle<double>& o) {
  Obstacle<Scalar> out;
  out.centre = o.centre.cast<Scalar>();
  out.velocity = o.velocity.cast<Scalar>();
  out.radius = static_cast<Scalar>(o.radius);
  if (o.time) out.time = static_cast<Scalar>(*o.time);
  return out;
}

template <int N, typename Scalar>
void bindPlanner(py::module_& m, const std::string& name) {
  using P = PyPlanner<N, Scalar>;
  using View = ResultView<N, Scalar>;
  py::class_<View>(m, (name + "Result").c_str(),
                   "What the planner's last step produced (mpc::StepResult), read in place: "
                   "the arrays are read-only views rewritten by the next step (copy to keep).")
      .def_property_readonly("status", [](const View& v) { return v.result->status; })
      .def_property_readonly("fallback", [](const View& v) { return v.result->fallback; })
      .def_property_readonly("hard_qp", [](const View& v) { return v.result->hard_qp; })
      .def_property_readonly("soft_qp", [](const View& v) { return v.result->soft_qp; })
      .def_property_readonly(
          "command",
          [](const View& v) { return readOnlyView(v.result->command.data(), 3, v.owner); })
      .def_property_readonly("planned_inputs",
                             [](const View& v) {
                               return readOnlyView(v.result->planned_inputs.data(), 3, N, v.owner);
                             })
      .def_property_readonly("predicted_states",
                             [](const View& v) {
                               return readOnlyView(v.result->predicted_states.data(), 6, N,
                                                   v.owner);
                             })
      .def_property_readonly("smoothing",
                             [](const View& v) {
                               const auto& s = v.result->smoothing;
                               py::dict d;
                               d["fed_state"] = readOnlyView(s.fed_state.data(), 6, v.owner);
                               d["error"] = s.error;
                               d["fed_measured"] = s.fed_measured;
                               d["reset"] = s.reset;
                               d["near_obstacle"] = s.near_obstacle;
                               return d;
                             })
      .def_property_readonly("rows",
                             [](const View& v) {
                               py::list rows;
                               for (int k = 0; k < v.result->num_rows; ++k) {
                                 const auto& row = v.result->rows[static_cast<std::size_t>(k)];
                                 rows.append(py::make_tuple(row.obstacle, row.sample));
                               }
                               return rows;
                             })
      .def_property_readonly("qp_solves", [](const View& v) { return v.result->qp_solves; })
      .def_property_readonly("active_set_changes",
                             [](const View& v) { return v.result->active_set_changes; })
      .def_property_readonly("qp", [](const View& v) { return v.result->qp; })
      .def_property_readonly("min_clearance",
                             [](const View& v) { return v.result->min_clearance; });
  // C-ordered: a 3×N reference is read row-major in place, anything else is copied first.
  using Reference = Eigen::Map<const Eigen::Matrix<Scalar, 3, N, Eigen::RowMajor>>;
  using Stacked = Eigen::Map<const Eigen::Matrix<Scalar, 3 * N, 1>>;
  py::class_<P>(m, name.c_str(), "mpc::Planner<N, Scalar> (use mpc.Planner(horizon, scalar))")
      .def(py::init([](const std::string& preset, const py::kwargs& config) {
             return std::make_unique<P>(makeConfig<Scalar>(preset, config));
           }),
           py::arg("preset") = "default")
      .def_property_readonly_static("horizon", [](py::object) { return N; })
      .def_property_readonly("scalar", [](P&) { return sizeof(Scalar) == 4 ? "float" : "double"; })
      .def_property_readonly("setup_status", [](P& p) { return p.get().setupStatus(); })
      .def_property_readonly("config_issue", [](P& p) { return p.get().configIssue(); })
      .def_property_readonly("config", [](P& p) { return configToDict(p.get().config()); })
      .def_property_readonly("time", [](P& p) { return p.get().time(); })
      .def_property_readonly("num_obstacles", [](P& p) { return p.get().numObstacles(); })
      .def(
          "set_obstacles",
          [](P& p, const std::vector<Obstacle<double>>& obstacles) {
            std::vector<Obstacle<Scalar>> converted;
            for (const auto& o : obstacles) converted.push_back(toObstacle<Scalar>(o));
            return p.get().setObstacles(converted);
          },
          py::arg("obstacles"),
          "Replaces the obstacle set; returns a PlannerSetupStatus (the old set is kept when "
          "refused).")
      .def("clear_obstacles", [](P& p) { p.get().clearObstacles(); })
      .def(
          "reset", [](P& p) { p.get().reset(); },
          "Forgets the previous plan, applied input and APS prediction; the clock runs on.")
      .def(
          "step",
          [](py::object self, const Numbers<Scalar>& state, const Numbers<Scalar>& reference,
             std::optional<double> time) {
            if (!isVector(state) || state.size() != 6) {
              throw py::value_error("state must have 6 entries (p, v)");
            }
            const bool as_matrix =
                reference.ndim() == 2 && reference.shape(0) == 3 && reference.shape(1) == N;
            const bool as_vector =
                reference.size() == 3 * N &&
                (reference.ndim() == 1 || (reference.ndim() == 2 && reference.shape(1) == 1));
            if (!as_matrix && !as_vector) {
              throw py::value_error("reference must be 3×" + std::to_string(N) +
                                    " or a vector of " + std::to_string(3 * N) + " entries");
            }
            P& p = self.cast<P&>();
            const State<Scalar> x = Eigen::Map<const State<Scalar>>(state.data());
            const auto run = [&](const auto& desired) {
              // The arrays stay alive (held by the call) while the planner reads them.
              py::gil_scoped_release release;
              if (time) {
                p.get().step(static_cast<Scalar>(*time), x, desired);
              } else {
                p.get().step(x, desired);
              }
            };
            if (as_matrix) {
              run(Reference(reference.data()));
            } else {
              run(Stacked(reference.data()));
            }
            return View{self, &p.get().result()};
          },
          py::arg("state"), py::arg("reference"), py::arg("time") = py::none(),
          "One MPC step: state (6), reference 3×N (column j: desired position at time + (j+1)h) "
          "or its columns stacked, [x1, y1, z1, x2, ...] (R.reshape(-1, order='F')). time: "
          "seconds (monotonic); None: h after the last step. Returns the result (a view of the "
          "planner's last step; the status of a refused step is in it, not raised). One planner "
          "must not be used from two threads at once: the GIL is released during the step.")
      .def_property_readonly("result",
                             [](py::object self) {
                               return View{self, &self.cast<P&>().get().result()};
                             })
      .def_property_readonly("previous_input", [](py::object self) {
        return readOnlyView(self.cast<P&>().get().previousInput().data(), 3, self);
      });
}

/// The planners of one scalar type, named Planner<N><suffix> for the
/// horizons mpc.HORIZONS lists.
template <typename Scalar>
void bindPlanners(py::module_& m, const std::string& suffix) {
  bindPlanner<10, Scalar>(m, "Planner10" + suffix);
  bindPlanner<20, Scalar>(m, "Planner20" + suffix);
  bindPlanner<40, Scalar>(m, "Planner40" + suffix);
}

}  // namespace mpc::python
