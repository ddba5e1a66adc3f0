"""The Python module against the C++ library: shapes and dtypes, statuses,
the QP against an independent KKT check, the closed loop against the C++
harness, views instead of copies, and the GIL released in long calls."""

import importlib.util
import os
import threading
import time

import numpy as np
import pytest

import mpc

SOURCE = os.environ.get("MPC_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))


def lemniscate_reference(k, n=20, h=0.2):
    return mpc.sample_horizon(mpc.Lemniscate(), k * h, h, n)


START = np.array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("horizon", mpc.HORIZONS)
@pytest.mark.parametrize("scalar,dtype", [("double", np.float64), ("float", np.float32)])
def test_shapes_and_dtypes(horizon, scalar, dtype):
    planner = mpc.Planner(horizon, scalar)
    assert planner.setup_status == mpc.PlannerSetupStatus.Success
    assert planner.horizon == horizon and planner.scalar == scalar
    r = planner.step(START.astype(dtype), lemniscate_reference(0, horizon).astype(dtype))
    assert r.status == mpc.PlannerStatus.Success and mpc.succeeded(r.status)
    assert r.command.shape == (3,) and r.command.dtype == dtype
    assert r.planned_inputs.shape == (3, horizon) and r.planned_inputs.dtype == dtype
    assert r.predicted_states.shape == (6, horizon)
    assert np.array_equal(r.command, r.planned_inputs[:, 0])
    assert r.fallback == mpc.Fallback.None_ and r.hard_qp == mpc.QpStatus.Optimal
    # The stacked 3N reference gives the same step.
    again = mpc.Planner(horizon, scalar)
    stacked = lemniscate_reference(0, horizon).astype(dtype).T.reshape(-1)
    assert np.array_equal(again.step(START.astype(dtype), stacked).command, r.command)


def test_result_arrays_are_views_of_the_planner():
    planner = mpc.Planner(20)
    first = planner.step(START, lemniscate_reference(0))
    command = first.command
    with pytest.raises(ValueError):
        command[0] = 1.0  # read-only
    second = planner.step(START, lemniscate_reference(1))
    assert np.shares_memory(command, second.command)  # no copy per step
    assert np.array_equal(command, second.command)


def test_bad_shapes_raise_and_refused_steps_return():
    planner = mpc.Planner(20)
    with pytest.raises(ValueError):
        planner.step(np.zeros(5), lemniscate_reference(0))
    with pytest.raises(ValueError):
        planner.step(START, np.zeros((3, 19)))
    with pytest.raises(TypeError):
        mpc.Planner(20, no_such_field=1.0)
    with pytest.raises(ValueError):
        mpc.Planner(15)
    with pytest.raises(ValueError):
        mpc.Planner(20, preset="other")
    nan_state = START.copy()
    nan_state[3] = np.nan
    r = planner.step(nan_state, lemniscate_reference(0))
    assert r.status == mpc.PlannerStatus.InvalidState and r.fallback == mpc.Fallback.Braking
    assert np.all(np.isfinite(r.command))
    far = np.full((3, 20), np.inf)
    assert planner.step(START, far).status == mpc.PlannerStatus.InvalidReference
    planner.step(START, lemniscate_reference(0), time=5.0)
    r = planner.step(START, lemniscate_reference(0), time=4.0)
    assert r.status == mpc.PlannerStatus.InvalidTime
    assert str(r.status) == "invalid time" == mpc.to_string(r.status)
    assert mpc.to_string(r.fallback) == "braking"


def test_planner_statuses_reachable():
    bad = mpc.Planner(20, sampling_time=-1.0)
    assert bad.setup_status == mpc.PlannerSetupStatus.InvalidConfig
    assert bad.config_issue == mpc.ConfigIssue.SamplingTime
    assert bad.step(START, lemniscate_reference(0)).status == mpc.PlannerStatus.InvalidConfig

    planner = mpc.Planner(20)
    assert planner.set_obstacles([mpc.Obstacle((0, 0, 0), radius=-1.0)]) == \
        mpc.PlannerSetupStatus.InvalidObstacle
    assert planner.set_obstacles([mpc.Obstacle((0.0, 0.0, 0.25), radius=0.25)]) == \
        mpc.PlannerSetupStatus.Success
    r = planner.step(START, lemniscate_reference(0))
    assert r.status == mpc.PlannerStatus.InsideObstacle and r.fallback == mpc.Fallback.SoftRows

    tight = mpc.Planner(20, active_set_budget=1)
    far = np.tile(np.array([[50.0], [-40.0], [30.0]]), (1, 20))
    assert tight.step(START, far).status == mpc.PlannerStatus.BudgetExhausted

    # Configuration round trip: every field by its C++ name.
    config = mpc.Planner(20, preset="paper").config
    assert config["row_policy"] == mpc.ObstacleRowPolicy.FirstCollision
    assert config["infeasible_rows"] == mpc.InfeasibleRows.Drop
    copy = mpc.Planner(20, **config)
    assert copy.config["continuous_clearance"] is False


def closed_loop_module():
    path = os.path.join(SOURCE, "examples", "python", "lemniscate.py")
    spec = importlib.util.spec_from_file_location("lemniscate_example", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_closed_loop_equals_the_cpp_run():
    example = closed_loop_module()
    states, commands, statuses, scenario, final = example.run("obstacle")
    cpp = mpc.sim.run("obstacle")[0]
    assert np.max(np.abs(states - cpp["true_states"])) <= 1e-12
    assert np.max(np.abs(commands - cpp["commands"])) <= 1e-12
    assert statuses == cpp["statuses"]
    ours = example.metrics(states, commands, scenario, final)
    assert ours["rmse_after_takeoff"] == pytest.approx(cpp["metrics"]["rmse_after_takeoff"],
                                                       abs=1e-12)
    assert ours["min_obstacle_distance"] == pytest.approx(
        cpp["metrics"]["min_obstacle_distance"], abs=1e-12)
    assert min(ours["min_obstacle_distance"]) > 0.25


def random_qp(rng, n, m):
    g = rng.standard_normal((n, n))
    h = g @ g.T + n * np.eye(n)
    f = rng.standard_normal(n) * 5
    a = rng.standard_normal((m, n))
    x0 = rng.standard_normal(n)
    la = a @ x0 - rng.uniform(0, 1, m)
    ua = a @ x0 + rng.uniform(0, 1, m)
    return h, f, -np.ones(n), np.ones(n) * 2, a, la, ua


@pytest.mark.parametrize("seed", range(20))
def test_qp_solutions_pass_an_independent_kkt_check(seed):
    rng = np.random.default_rng(seed)
    n, m = 12, 8
    h, f, lb, ub, a, la, ua = random_qp(rng, n, m)
    solver = mpc.QpSolver(n, m)
    assert solver.set_hessian(h) == mpc.QpSetupStatus.Success
    status = solver.solve(f, lb, ub, a, la, ua)
    if status == mpc.QpStatus.Infeasible:
        return
    assert status == mpc.QpStatus.Optimal and solver.info.tolerance_ratio <= 1
    x, yb, yr = solver.solution, solver.bound_multipliers, solver.row_multipliers[:m]
    ld = np.longdouble
    stationarity = h.astype(ld) @ x.astype(ld) + f + yb + a.T.astype(ld) @ yr.astype(ld)
    assert np.max(np.abs(stationarity)) <= 1e-9 * (1 + np.max(np.abs(f)))
    ax = a @ x
    assert np.all(x >= lb - 1e-9) and np.all(x <= ub + 1e-9)
    assert np.all(ax >= la - 1e-9) and np.all(ax <= ua + 1e-9)
    # Signs: positive at an active upper side, negative at a lower one, zero off.
    for y, value, lo, hi in ((yb, x, lb, ub), (yr, ax, la, ua)):
        assert np.all((y <= 1e-12) | (np.abs(value - hi) <= 1e-8))
        assert np.all((y >= -1e-12) | (np.abs(value - lo) <= 1e-8))


def test_qp_statuses_and_shapes():
    solver = mpc.QpSolver(2, 1)
    assert solver.solve(np.zeros(2), -np.ones(2), np.ones(2)) == mpc.QpStatus.InvalidInput
    assert solver.set_hessian(-np.eye(2)) == mpc.QpSetupStatus.NotPositiveDefinite
    assert solver.set_hessian(np.array([[1.0, 2.0], [0.0, 1.0]])) == \
        mpc.QpSetupStatus.InvalidInput
    assert solver.set_hessian(np.eye(2)) == mpc.QpSetupStatus.Success
    with pytest.raises(ValueError):
        solver.set_hessian(np.eye(3))
    with pytest.raises(ValueError):
        solver.solve(np.zeros(3), -np.ones(2), np.ones(2))
    # x₁ + x₂ ≥ 3 with x ≤ 1: infeasible, proved by a dual ray.
    assert solver.solve(np.zeros(2), -np.ones(2), np.ones(2), np.array([[1.0, 1.0]]),
                        np.array([3.0]), np.array([np.inf])) == mpc.QpStatus.Infeasible
    single = mpc.QpSolver(2, 0, scalar="float")
    assert single.set_hessian(np.eye(2, dtype=np.float32)) == mpc.QpSetupStatus.Success
    assert single.solve(np.array([-1, -1], np.float32), -np.ones(2, np.float32),
                        np.ones(2, np.float32)) == mpc.QpStatus.Optimal
    assert single.solution.dtype == np.float32


def test_attitude_map():
    m = mpc.AttitudeThrustMap()
    assert m.setup_status == mpc.AttitudeMapStatus.Success
    status, command = m.exact(np.array([0.5, 0.0, 0.0]))
    assert status == mpc.AttitudeMapStatus.Success and command.pitch > 0
    assert mpc.succeeded(status)
    status, back = m.acceleration(command)
    assert np.allclose(back, [0.5, 0.0, 0.0], atol=1e-12)
    status, limited = m.exact(np.array([30.0, 0.0, 0.0]))
    assert status == mpc.AttitudeMapStatus.Limited and mpc.succeeded(status)
    assert m.exact(np.array([0.0, 0.0, -20.0]))[0] == mpc.AttitudeMapStatus.BelowFreeFall
    assert m.exact(np.array([np.nan, 0.0, 0.0]))[0] == mpc.AttitudeMapStatus.InvalidInput
    status, ned = m.to_ned_frd(command, mpc.WorldFrame.EastNorthUp)
    assert status == mpc.AttitudeMapStatus.Success
    assert ned.pitch == pytest.approx(-command.pitch)
    assert ned.yaw == pytest.approx(np.pi / 2)
    bad = mpc.AttitudeThrustMap(mass=-1.0)
    assert bad.setup_status == mpc.AttitudeMapStatus.InvalidSettings
    status, fallback = bad.exact(np.zeros(3))
    assert status == mpc.AttitudeMapStatus.InvalidSettings and fallback.limited


def test_gil_is_released_during_a_long_solve():
    rng = np.random.default_rng(3)
    n, m = 400, 400
    h, f, lb, ub, a, la, ua = random_qp(rng, n, m)
    solver = mpc.QpSolver(n, m)
    assert solver.set_hessian(h) == mpc.QpSetupStatus.Success
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    time.sleep(0.01)
    started = time.perf_counter()
    solver.solve(f, lb, ub, a, la, ua)
    ended = time.perf_counter()
    stop.set()
    counter.join()
    inside = [t for t in ticks if started + 0.005 < t < ended - 0.005]
    if ended - started < 0.05:
        pytest.skip(f"the solve took {ended - started:.3f} s: too short to tell")
    assert len(inside) >= 3, "no Python thread ran while the solver worked"


def test_reference_layouts_are_read_in_place_and_agree():
    reference = lemniscate_reference(3)
    assert reference.flags.c_contiguous
    commands = []
    for layout in (reference, np.asfortranarray(reference), reference.reshape(-1, order="F"),
                   np.hstack([reference, reference])[:, :20]):
        planner = mpc.Planner(20)
        commands.append(np.array(planner.step(START, layout).command))
    for command in commands[1:]:
        assert np.array_equal(command, commands[0])
    with pytest.raises(ValueError):
        mpc.Planner(20).step(START, reference.reshape(1, -1, order="F"))


def test_broadcast_and_reversed_arrays_are_read_as_numpy_shows_them():
    # A broadcast view (zero strides) was read as a dense block past its data, and
    # negative strides were refused with TypeError (found by a review).
    goal = np.array([1.0, 2.0, 3.0])
    backing = np.full(200, 77.0)
    backing[:3] = goal
    broadcast = np.broadcast_to(backing[:3, None], (3, 20))
    assert broadcast.strides[1] == 0
    expected = mpc.Planner(20).step(START, np.ascontiguousarray(broadcast)).command.copy()
    assert np.array_equal(mpc.Planner(20).step(START, broadcast).command, expected)
    state = np.broadcast_to(np.array([0.5]), (6,))
    assert np.array_equal(mpc.Planner(20).step(state, broadcast).command,
                          mpc.Planner(20).step(state.copy(), broadcast.copy()).command)
    reference = lemniscate_reference(0)
    flipped = np.ascontiguousarray(reference[:, ::-1])[:, ::-1]  # negative strides
    assert flipped.strides[1] < 0
    assert np.array_equal(mpc.Planner(20).step(START[::-1].copy()[::-1], flipped).command,
                          mpc.Planner(20).step(START, reference).command)


def test_arrays_of_the_wrong_shape_raise_value_error():
    planner = mpc.Planner(20)
    solver = mpc.QpSolver(2, 1)
    attitude = mpc.AttitudeThrustMap()
    for call in (lambda: planner.step(np.zeros((2, 3)), lemniscate_reference(0)),
                 lambda: planner.step(START, np.zeros((3, 20, 1))),
                 lambda: mpc.step_model(np.zeros(5), np.zeros(3), 0.2),
                 lambda: attitude.exact(np.zeros(2)),
                 lambda: mpc.Obstacle(centre=(1.0, 2.0)),
                 lambda: solver.set_hessian(np.eye(2)[:, :, None]),
                 lambda: solver.solve(np.zeros((2, 2)), -np.ones(2), np.ones(2)),
                 lambda: solver.solve(np.zeros(2), -np.ones(2), np.ones(2),
                                      np.zeros((1, 2, 1)), np.zeros(1), np.ones(1))):
        with pytest.raises(ValueError):
            call()
    obstacle = mpc.Obstacle(centre=(0.0, 0.0, 0.75))
    with pytest.raises(ValueError):
        obstacle.centre = (1.0, 2.0)
    with pytest.raises(TypeError):
        mpc.step_model(np.array(["a"] * 6), np.zeros(3), 0.2)


def test_wrong_values_name_their_field():
    with pytest.raises(TypeError, match="tracking_weight"):
        mpc.Planner(20, tracking_weight=(1, 2))
    with pytest.raises(TypeError, match="sampling_time"):
        mpc.Planner(20, sampling_time="x")
    with pytest.raises(TypeError, match="qp"):
        mpc.Planner(20, qp=mpc.QpSettingsFloat())
    with pytest.raises(ValueError):
        mpc.Planner(20.0)
    with pytest.raises(ValueError):
        mpc.sim.run("obstacle", 20, "bogus")


def test_fallback_statuses_when_the_qp_gives_no_answer():
    settings = mpc.QpSettings()
    settings.max_iterations = 1
    planner = mpc.Planner(20, qp=settings)
    far = np.tile(np.array([[50.0], [-40.0], [30.0]]), (1, 20))
    first = planner.step(START, far)
    assert first.status == mpc.PlannerStatus.Braking and first.hard_qp == mpc.QpStatus.IterationLimit
    second = planner.step(START, far)
    assert second.status == mpc.PlannerStatus.PreviousPlanUsed
    assert second.fallback == mpc.Fallback.PreviousPlan
    assert np.all(np.isfinite(second.command))


def test_warm_start_refuses_what_is_not_a_side():
    solver = mpc.QpSolver(2, 0)
    assert solver.set_warm_start(np.array([0, 1])) == mpc.QpSetupStatus.Success
    assert solver.set_warm_start(np.array([0, 1, 0])) == mpc.QpSetupStatus.InvalidInput
    with pytest.raises(ValueError):
        solver.set_warm_start(np.array([300, 0]))
    with pytest.raises(ValueError):  # would wrap to -1 as a signed integer
        solver.set_warm_start(np.array([2**64 - 1, 0], dtype=np.uint64))
    with pytest.raises(TypeError):
        solver.set_warm_start(np.array([0.7, 0.0]))


def test_every_enum_has_the_library_text():
    for value, text in ((mpc.Fallback.SoftRows, "soft rows"), (mpc.InfeasibleRows.Drop, "drop"),
                        (mpc.ConfigIssue.None_, "none"), (mpc.QpStatus.Optimal, "optimal"),
                        (mpc.AttitudeMapStatus.Limited, "success, limited by tilt or thrust limits")):
        assert str(value) == text == mpc.to_string(value)
    assert mpc.to_string(mpc.SmoothingMode.Continuous) == "cps"
    assert mpc.succeeded(mpc.QpSetupStatus.Success)
    assert not mpc.succeeded(mpc.PlannerSetupStatus.InvalidObstacle)
