"""Benchmark of configuration control (k1207.control) against Pinocchio's bare Jacobian, same process.

    python benchmarks/control.py            # 15 interleaved repeats
    python benchmarks/control.py --quick    # 5 repeats

One ``ConfigurationController.step`` (kinematics at q, task error, σ_min(J^A), prioritised DLS,
limits: one compiled call behind a Python method) is timed against Pinocchio's bare
``computeJointJacobians`` + ``getJointJacobian`` on the same K-1207 model (built from the same
URDF) at the same q, interleaved repeat by repeat; the ratio reported is the median of the
per-repeat ratios (timings on a shared machine are noisy: medians). Also timed: a whole 10 s
trajectory at 1 kHz (10 001 steps) through ``k1207.control.track`` (the loop in one compiled call),
with and without the validation and feedforward of the samples, and the public-API path
(Pinocchio-evaluated arm) for comparison.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import timeit

import numpy as np
import pinocchio as pin

from k1207 import K1207
from k1207.control import Circle, ConfigurationController, feedforward, sinusoid, track

Q0 = np.array([0.52, -0.81, 0.97, 0.89, -1.13, 1.32, 0.63])
LWA = pin.LOCAL_WORLD_ALIGNED


def per_call(fn, number: int) -> float:
    return timeit.timeit(fn, number=number) / number


def best_of(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    repeats = 5 if args.quick else 15
    arm = K1207()
    m = arm.model
    d = m.createData()
    q = Q0.copy()
    t = np.arange(0.0, 10.0 + 5e-4, 1e-3)
    T_d, _ = Circle(arm.fk(Q0), 0.05, 0.2, 10.0)(t)
    psi_d, _ = sinusoid(arm.elbow_angle(Q0), np.deg2rad(60.0), 10.0)(t)
    ctl = ConfigurationController(arm)
    Td, psi, tw = T_d[1].copy(), float(psi_d[1]), np.zeros(6)

    def pin_call() -> None:
        pin.computeJointJacobians(m, d, q)
        pin.getJointJacobian(m, d, 7, LWA)

    def step() -> None:
        ctl.step(q, Td, psi, tw, 0.0, 1e-3)

    step()
    track(arm, Q0, t[:10], T_d[:10], psi_d[:10])  # compile / load from cache outside the timings
    number = 20000
    ratios, ours, theirs = [], [], []
    for _ in range(repeats):
        a = per_call(pin_call, number)
        b = per_call(step, number)
        ours.append(b)
        theirs.append(a)
        ratios.append(b / a)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; {repeats} interleaved repeats")
    print()
    print("| what | median time | ratio to Pinocchio's computeJointJacobians + getJointJacobian |")
    print("|---|---|---|")
    print(f"| Pinocchio computeJointJacobians + getJointJacobian | {statistics.median(theirs) * 1e6:.2f} µs | 1 |")
    print(
        f"| ConfigurationController.step (K-1207, compiled) | {statistics.median(ours) * 1e6:.2f} µs | "
        f"{statistics.median(ratios):.2f}× (median of per-repeat ratios; target ≤ 5×) |"
    )
    tw_all, pd_all = feedforward(t, T_d, psi_d)
    whole = best_of(lambda: track(arm, Q0, t, T_d, psi_d), repeats)
    loop = best_of(lambda: track(arm, Q0, t, T_d, psi_d, twist_d=tw_all, psidot_d=pd_all), repeats)
    slow_arm = K1207(backend="pinocchio")
    slow = best_of(lambda: track(slow_arm, Q0, t[:1001], T_d[:1001], psi_d[:1001]), 1) * 10
    pin_steps = best_of(lambda: [pin_call() for _ in range(len(t))], repeats)
    print(
        f"| track, 10 s at 1 kHz ({len(t)} steps), feedforward from the samples | {whole * 1e3:.1f} ms (best) | "
        f"{whole / pin_steps:.2f}× {len(t)} bare Pinocchio calls ({pin_steps * 1e3:.1f} ms); target ≤ 200 ms |"
    )
    print(f"| track, 10 s at 1 kHz, feedforward given | {loop * 1e3:.1f} ms (best) | {loop / pin_steps:.2f}× |")
    print(
        f"| track on the Pinocchio-evaluated K-1207 (public API per step), 1 s × 10 | {slow * 1e3:.0f} ms | "
        f"{slow / pin_steps:.1f}× |"
    )


if __name__ == "__main__":
    main()
