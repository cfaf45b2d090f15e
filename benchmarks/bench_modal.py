"""Median wall time of modal.solve on case 3 (5 modes, dt = 1e-3: 10 000 steps), against
scipy's solve_ivp (DOP853, rtol 1e-8) integrating the same system, measured in the same run.

    python benchmarks/bench_modal.py [--repeat 11] [--baseline-repeat 3]

Prints the medians, the ratios to the baseline, and how far each run is from the baseline's
tip deflections. The baseline evaluates the system's coefficients at every time DOP853 asks
for (that is what integrating it with a general ODE solver costs); its number of right-hand
side evaluations and their unit cost are printed too, so the ratio can be read.
"""

import argparse
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

from flexarm import modal
from flexarm.arm import cases
from flexarm.timestep import schemes
from flexarm.timestep.driver import grid
from flexarm.modal.system import ModalSystem


def median_time(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def solve_ivp_run(case, n_modes, dt, formulation):
    """The same first-order system y = [x, x'] through DOP853, segment by segment, with the
    same velocity jumps; the coefficients are evaluated at each time the integrator asks for."""
    system = ModalSystem(case, n_modes, formulation)
    x, v = system.initial_state()
    n = system.n_dof
    if 0.0 in system.jump_times:
        v = v + system.velocity_jump(0.0, x)
    tips, calls = [system.observe(np.zeros(1), np.zeros(1, bool), x[None])], [0]
    for h, t in grid(case.t_end, dt, system.breaks, system.min_steps):
        end = t[-1]

        def rhs(time, y):
            ops = system.operators(np.array([time]), np.array([time >= end]))
            M, C, K = (a[0] for a in ops.dense())
            return np.concatenate([y[n:], np.linalg.solve(M, -(C @ y[n:] + K @ y[:n] + ops.F[0]))])

        sol = solve_ivp(rhs, (t[0], end), np.concatenate([x, v]), method="DOP853", rtol=1e-8,
                        atol=1e-12, t_eval=t)
        calls[0] += sol.nfev
        X = sol.y[:n].T
        tips.append(system.observe(t[1:], t[1:] >= end, X[1:]))
        x, v = sol.y[:n, -1], sol.y[n:, -1]
        if end in system.jump_times and end < case.t_end:
            v = v + system.velocity_jump(end, x)
    return np.concatenate(tips), calls[0]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=11)
    p.add_argument("--baseline-repeat", type=int, default=3)
    p.add_argument("--formulation", default="consistent")
    args = p.parse_args()
    case = cases.get("case3")
    n_modes, dt = 5, 1e-3
    modal.solve(case, n_modes, dt, args.formulation, "central-difference")          # warm up
    base_t, (base, nfev) = median_time(lambda: solve_ivp_run(case, n_modes, dt, args.formulation),
                                       args.baseline_repeat)
    scale = np.max(np.abs(base[:, :2]))
    print(f"modal.solve, case3, {n_modes} modes, dt = {dt:g} s (10 000 steps), formulation {args.formulation}")
    print(f"{'run':34s} {'median':>10s} {'vs solve_ivp':>13s} {'max |tip - DOP853| / max|tip|':>31s}")
    print(f"{'solve_ivp DOP853 rtol 1e-8':34s} {base_t:9.4f}s {1.0:12.1f}x {0.0:31.2e}")
    print(f"  ({nfev} right-hand side evaluations, {1e6 * base_t / nfev:.0f} us each)")
    for name in schemes.INTEGRATORS:
        t, r = median_time(lambda: modal.solve(case, n_modes, dt, args.formulation, name), args.repeat)
        err = max(np.max(np.abs(r.tip_v - base[:, 0])), np.max(np.abs(r.tip_w - base[:, 1]))) / scale
        print(f"{'modal ' + name:34s} {t:9.4f}s {base_t / t:11.1f}x faster {err:24.2e}")


if __name__ == "__main__":
    main()
