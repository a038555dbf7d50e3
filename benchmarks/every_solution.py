"""Benchmark of the every-solution calls (k1207.solutions) on the K-1207, its zero-offset arm and the Panda.

    python benchmarks/every_solution.py              # N = 100 random reachable poses per arm, about 20 s
    python benchmarks/every_solution.py --n 300      # more poses

Poses are 0T_ee(q) of random q (uniform in [−π, π]⁷ for the K-1207 arms, inside the limits of the
K-1207 with the URDF limits of viz/psi_map.py; inside the real joint limits for the Panda, which
needs example-robot-data and is skipped without it), ψ = ψ(q). Each
call is timed per pose after a warm-up call (numba kernels loaded); the table gives the median
and the 90th percentile over the poses, and the median as a multiple of one Pinocchio
``forwardKinematics`` and of one compiled ``arm.ik`` (both timed in the same run, on the same
machine), so the numbers read as ratios too. The map rows are poses per second of
``feasible_fraction_map`` over the same poses one pose at a time (``threads=False``: each pose's
search still finds its side seeds on a second thread) and on the pool (one pose per thread).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import timeit
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from kinematics import machine, machine_line

from k1207 import K1207
from k1207.exceptions import IncompleteSearch
from k1207.ik.limits import JointLimits
from k1207.solutions import feasible_fraction_map

TARGET_MS = 2.0  # the target: ik_all and psi_intervals median per pose


def arms_to_run() -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = [("K-1207", K1207()), ("zero-offset", K1207(zero_offset=True))]
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "viz"))
    try:
        from psi_map import LIMITS, limited_k1207  # the K-1207 of the README's map: limits set in its URDF
    except ImportError as exc:  # matplotlib missing (the viz extra)
        print(f"K-1207 with URDF limits skipped: {exc}", file=sys.stderr)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            shown = ", ".join(
                f"q{name[-1]} ±{hi:g}" if lo == -hi else f"q{name[-1]} [{lo:g}, {hi:g}]"
                for name, (lo, hi) in LIMITS.items()
            )
            out.append((f"K-1207 ({shown})", limited_k1207(Path(tmp))))
    try:
        from k1207.arms import panda

        out.append(("Panda (real limits)", panda()))
    except Exception as exc:  # example-robot-data missing (an optional extra)
        print(f"Panda skipped: {type(exc).__name__}: {exc}", file=sys.stderr)
    return out


def poses(arm: Any, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """n (q, T, ψ) of random q inside the joint limits (full-turn joints: [−π, π])."""
    lim = JointLimits.of(arm)
    lo = np.where(lim.clamp, lim.lower, -np.pi)
    hi = np.where(lim.clamp, lim.upper, np.pi)
    out = []
    for q in rng.uniform(lo, hi, (n, 7)):
        out.append((q, arm.fk(q), float(arm.elbow_angle(q))))
    return out


def per_pose(fn: Callable[[np.ndarray, float], object], cases: list[Any]) -> tuple[list[float], int]:
    """Seconds of each call over the poses, and how many raised IncompleteSearch (timed all the same)."""
    times, failed = [], 0
    for _, T, psi in cases:
        t = time.perf_counter()
        try:
            fn(T, psi)
        except IncompleteSearch:
            failed += 1
        times.append(time.perf_counter() - t)
    return times, failed


def ms(x: float) -> str:
    return f"{x * 1e3:.2f}"


def run(n: int, seed: int) -> None:
    m = machine()
    rows = []
    for name, arm in arms_to_run():
        cases = poses(arm, n, np.random.default_rng(seed))
        q0, T0, psi0 = cases[0]
        arm.ik_all(T0, psi0), arm.psi_intervals(T0), arm.self_motion_loops(T0), arm.ik(T0, psi0)  # warm-up
        data = arm.model.createData()
        fk = timeit.timeit(lambda: pin.forwardKinematics(arm.model, data, q0), number=20_000) / 20_000  # noqa: B023
        ik_times, _ = per_pose(lambda T, psi: arm.ik(T, psi), cases)  # noqa: B023
        ik = statistics.median(ik_times)
        calls = {
            "ik_all": lambda T, psi: arm.ik_all(T, psi),  # noqa: B023
            "psi_intervals": lambda T, psi: arm.psi_intervals(T),  # noqa: B023
            "self_motion_loops": lambda T, psi: arm.self_motion_loops(T),  # noqa: B023
        }
        for call, fn in calls.items():
            times, failed = per_pose(fn, cases)
            med, p90 = statistics.median(times), float(np.percentile(times, 90))
            note = f" ({failed} incomplete)" if failed else ""
            rows.append(
                [name, call + note, ms(med), ms(p90), f"{med / fk:,.0f}", f"{med / ik:,.0f}",
                 "—" if call == "self_motion_loops" else "met" if med * 1e3 <= TARGET_MS else "not met"]
            )  # fmt: skip
        # another ψ at a pose whose loops are known (a ψ sweep): the loops traced once, outside the timing
        reuse = []
        for _, T, psi in cases:
            try:
                loops = arm.self_motion_loops(T)
            except IncompleteSearch:
                continue
            t = time.perf_counter()
            arm.ik_all(T, psi, loops=loops)
            reuse.append(time.perf_counter() - t)
        if reuse:
            med = statistics.median(reuse)
            rows.append([name, "ik_all, loops given (one more ψ)", ms(med), ms(float(np.percentile(reuse, 90))),
                         f"{med / fk:,.0f}", f"{med / ik:,.0f}", "—"])  # fmt: skip
        Ts = np.array([T for _, T, _ in cases])
        rates = []
        for threads in (False, True):
            t = time.perf_counter()
            feasible_fraction_map(arm, Ts, incomplete=True, threads=threads)
            rates.append(len(Ts) / (time.perf_counter() - t))
        rows.append([name, "feasible_fraction_map", f"{rates[0]:.0f} poses/s (one at a time)",
                     f"{rates[1]:.0f} poses/s (pool, ×{rates[1] / rates[0]:.2f})", "", "", ""])  # fmt: skip
        rows.append(
            [name, "reference", f"forwardKinematics {fk * 1e6:.2f} µs", f"arm.ik {ik * 1e6:.1f} µs", "", "", ""]
        )
    print(f"machine: {machine_line(m, [round(x, 2) for x in os.getloadavg()])}")
    print(f"poses: {n} per arm (seed {seed}); target: ik_all and psi_intervals median ≤ {TARGET_MS} ms per pose\n")
    header = ["arm", "call", "median ms", "p90 ms", "median / Pinocchio FK", "median / arm.ik", f"≤ {TARGET_MS} ms"]
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---" for _ in header) + "|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100, help="random poses per arm (≥ 1)")
    parser.add_argument("--seed", type=int, default=1207)
    args = parser.parse_args()
    if args.n < 1:
        parser.error("--n must be ≥ 1")
    run(args.n, args.seed)
