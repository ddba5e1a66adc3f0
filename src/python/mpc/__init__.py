"""mpc: model predictive control of quadcopters, from Python.

The same compiled planner, QP solver and attitude map as the C++ library
(the extension module mpc._mpc). Statuses are enums: a refused step is
reported in its result, exactly as in C++, and still carries a safe command;
array arguments of the wrong shape raise ValueError (any dtype, order or
strides is taken: a copy is made where needed), arguments that are not
numbers, unknown options, and configuration fields of the wrong type or
shape TypeError. An object (planner, solver) must not be used from two threads at
once: the GIL is released while it works.
"""

from . import _mpc
from ._mpc import (AffineCoefficients, AttitudeCommand, AttitudeMapStatus,
                   AttitudeThrustMap, ConfigIssue, Fallback, InfeasibleRows,
                   Lemniscate, NedFrdSetpoint, Obstacle, ObstacleRowPolicy,
                   PlannerSetupStatus, PlannerStatus, QpInfo, QpSettings,
                   QpSetupStatus, QpStatus, SmoothingMode, WorldFrame,
                   sample_horizon, sim, step_model, succeeded,
                   to_string)

__version__ = _mpc.__version__

#: Horizons compiled into the module, for both scalars.
HORIZONS = (10, 20, 40)
SCALARS = ("double", "float")


def _scalar_suffix(scalar):
    if scalar not in SCALARS:
        raise ValueError(f"scalar must be one of {SCALARS}, not {scalar!r}")
    return "Double" if scalar == "double" else "Float"


def Planner(horizon=20, scalar="double", preset="default", **config):
    """mpc::Planner<horizon, scalar>: the paper's MPC step.

    preset: "default" (the library's rules) or "paper" (PlannerConfig::paper()).
    config: any PlannerConfig field by its C++ name, e.g. sampling_time=0.2,
    input_lower=(-1, -1, -1), row_policy=ObstacleRowPolicy.FirstCollision,
    qp=QpSettings(). Check planner.setup_status (and config_issue).

    planner.step(state, reference, time=None) returns the step's result
    (mpc::StepResult): status, fallback, hard_qp, soft_qp, command (3),
    planned_inputs (3×N), predicted_states (6×N), smoothing, rows
    [(obstacle, sample)], qp_solves, active_set_changes, qp (QpInfo),
    min_clearance. Its arrays are read-only views of the planner's memory,
    rewritten by the next step: copy them to keep them.
    """
    if type(horizon) is not int or horizon not in HORIZONS:
        raise ValueError(f"horizon must be one of {HORIZONS}, not {horizon!r}")
    cls = getattr(_mpc, f"Planner{horizon}{_scalar_suffix(scalar)}")
    return cls(preset, **config)


def QpSolver(num_vars, max_rows=0, scalar="double"):
    """mpc::QpSolver<scalar> with run-time sizes: minimise ½xᵀHx + fᵀx
    subject to lb ≤ x ≤ ub and lA ≤ Ax ≤ uA (H positive definite)."""
    return getattr(_mpc, f"QpSolver{_scalar_suffix(scalar)}")(num_vars, max_rows)


QpSettingsFloat = _mpc.QpSettingsFloat
QpInfoFloat = _mpc.QpInfoFloat
