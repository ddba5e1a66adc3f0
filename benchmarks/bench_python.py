#!/usr/bin/env python3
"""The Python call overhead of one planner step (N = 20, the paper's obstacle
run): each step timed around planner.step() from Python, against the same
steps timed around Planner::step() inside the C++ harness (mpc.sim.run).

    PYTHONPATH=build/release/python /usr/bin/python3 benchmarks/bench_python.py [REPEATS]
"""

import platform
import statistics
import sys
import time

import numpy as np

import mpc


def python_steps(scenario):
    h = scenario["sampling_time"]
    planner = mpc.Planner(20, sampling_time=h)
    planner.set_obstacles(scenario["obstacles"])
    path = mpc.Lemniscate()
    kicks = {step: a for step, a in scenario["disturbances"]}
    x = np.array(scenario["start"], dtype=float)
    references = [mpc.sample_horizon(path, k * h, h, 20) for k in range(scenario["steps"])]
    times = []
    for k in range(scenario["steps"]):
        started = time.perf_counter_ns()
        result = planner.step(x, references[k])
        times.append((time.perf_counter_ns() - started) / 1000.0)
        x = mpc.step_model(x, result.command + kicks.get(k, np.zeros(3)), h)
    return times


def main():
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    scenario = mpc.sim.scenario("obstacle")
    py, cpp = [], []
    for _ in range(repeats):
        py += python_steps(scenario)
        cpp += mpc.sim.run("obstacle")[0]["solve_us"]
    py_median, cpp_median = statistics.median(py), statistics.median(cpp)
    print(f"machine: {platform.machine()}, {platform.processor() or platform.node()}, "
          f"Python {platform.python_version()}, mpc {mpc.__version__}")
    print(f"steps: {len(py)} (obstacle run × {repeats})")
    print(f"python planner.step: median {py_median:.2f} µs, max {max(py):.1f} µs")
    print(f"c++ Planner::step:   median {cpp_median:.2f} µs, max {max(cpp):.1f} µs")
    print(f"overhead (median difference): {py_median - cpp_median:.2f} µs per step")


if __name__ == "__main__":
    main()
