#!/usr/bin/env python3
"""The paper's obstacle scenario in closed loop from Python.

The planner is the compiled mpc::Planner<20>; the plant is the point-mass
model itself (mpc.step_model), as in the C++ example's linear plant. Prints
the metrics next to the C++ run of the same scenario (mpc.sim.run) and, with
--plot FILE, draws the path around the sphere.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/lemniscate.py --plot path.png
"""

import argparse

import numpy as np

import mpc


def run(name="obstacle", horizon=20):
    """Closed loop: returns (true states K×6, commands K×3, statuses, scenario)."""
    scenario = mpc.sim.scenario(name)
    h = scenario["sampling_time"]
    planner = mpc.Planner(horizon, sampling_time=h, smoothing=scenario["smoothing"])
    assert mpc.succeeded(planner.setup_status), planner.config_issue
    assert mpc.succeeded(planner.set_obstacles(scenario["obstacles"]))
    path = mpc.Lemniscate()
    kicks = {}
    for step, acceleration in scenario["disturbances"]:
        kicks[step] = kicks.get(step, np.zeros(3)) + acceleration
    x = np.array(scenario["start"], dtype=float)
    states, commands, statuses = [], [], []
    for k in range(scenario["steps"]):
        reference = mpc.sample_horizon(path, k * h, h, horizon)
        result = planner.step(x, reference)
        states.append(x.copy())
        commands.append(np.array(result.command))
        statuses.append(result.status)
        x = mpc.step_model(x, result.command + kicks.get(k, np.zeros(3)), h)
    return np.array(states), np.array(commands), statuses, scenario, x


def metrics(states, commands, scenario, final_state, horizon=20):
    """RMSE after take-off (from 10h on) and the closest approach at the samples."""
    h = scenario["sampling_time"]
    path = mpc.Lemniscate()
    after = np.vstack([states[1:], final_state])  # position at (k+1)h
    errors = np.array([np.linalg.norm(after[k, :3] - path((k + 1) * h))
                       for k in range(len(states))])
    times = np.arange(len(states)) * h  # the call's time
    rmse_after_takeoff = float(np.sqrt(np.mean(errors[times >= 10 * h - 1e-9] ** 2)))
    every = np.vstack([states, final_state])
    closest = [float(np.min(np.linalg.norm(every[:, :3] - o.centre, axis=1)))
               for o in scenario["obstacles"]]
    return {"rmse_after_takeoff": rmse_after_takeoff, "min_obstacle_distance": closest}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", help="write a top view of the path to this file")
    args = parser.parse_args()
    states, commands, statuses, scenario, final = run()
    ours = metrics(states, commands, scenario, final)
    cpp = mpc.sim.run("obstacle")[0]["metrics"]
    print(f"python: rmse_after_takeoff={ours['rmse_after_takeoff']:.6f} m "
          f"min_obstacle_distance={ours['min_obstacle_distance'][0]:.6f} m")
    print(f"c++:    rmse_after_takeoff={cpp['rmse_after_takeoff']:.6f} m "
          f"min_obstacle_distance={cpp['min_obstacle_distance'][0]:.6f} m")
    clean = sum(mpc.succeeded(s) for s in statuses)
    print(f"steps: {len(statuses)}, succeeded: {clean}")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4))
        t = np.linspace(0, 20, 400)
        ref = np.array([mpc.Lemniscate()(s) for s in t])
        ax.plot(ref[:, 0], ref[:, 1], "--", color="grey", label="reference")
        ax.plot(states[:, 0], states[:, 1], label="flown (Python)")
        for o in scenario["obstacles"]:
            ax.add_patch(plt.Circle(o.centre[:2], o.radius, color="tab:red", alpha=0.3))
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend()
        fig.savefig(args.plot, dpi=120, bbox_inches="tight")
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
