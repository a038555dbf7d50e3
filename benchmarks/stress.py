"""Stress checks at scale (off by default, not in CI): property, IK-honesty and thread checks.

    python benchmarks/stress.py [--n 2000] [--ik-n 200] [--py-n 20] [--seed 1207]

Use ``--n 100000 --ik-n 100000`` for the 10^5 runs (tens of minutes on one core). Prints a table:

* **property**: the compiled K-1207 against the Pinocchio evaluator (``K1207(backend="pinocchio")``)
  on fk, ^0J_ee (rows [ω; v]), ψ and J^ψ over n uniform random q in [−π, π]^7: max |difference|;
* **ik honesty**: targets (0T7(q*), ψ(q*)) from ik-n random q* for ``arm.ik`` (and py-n for the
  Python path ``k1207.ik.solve.solve_ik``, whose self-motion walk brackets folds), solved seeded (q0 = q* + N(0, 0.4))
  and unseeded; every returned q is checked here with an independent FK (the reference D-H
  iteration k1207.dh.link_transforms) and ψ from eq. 6 written out: success must hold exactly when
  every recomputed residual ≤ tol = 1e-12 (plus 1e-14 for the FK rounding difference) — a
  "success" above tol is dishonest, a failure whose recomputed residuals are all ≤ tol − 1e-14 is
  too; failures (misses on reachable targets) are counted;
* **threads**: one arm of each backend shared by 4 threads on the same inputs (fk, jacobian,
  elbow_angle, elbow_jacobian in chunks, ik calls) against single-threaded results, bit for bit.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from k1207 import K1207
from k1207.dh import link_transforms
from k1207.ik.solve import solve_ik

TOL = 1e-12
ROUNDING = 1e-14  # reference iteration vs compiled FK on 0T7 entries
QUANTITIES = ("fk", "jacobian", "elbow_angle", "elbow_jacobian")


def reference(q: np.ndarray) -> tuple[np.ndarray, float]:
    """0T7 and ψ (eq. 6, V̂ = +z) from the reference D-H iteration."""
    T = link_transforms(q, False)
    S, E, W = T[1, :3, 3], T[4, :3, 3], T[7, :3, 3]
    w = (W - S) / np.linalg.norm(W - S)
    p = (E - S) - w * (w @ (E - S))
    V = np.array([0.0, 0.0, 1.0])
    return T[7], float(np.arctan2(w @ np.cross(V, p), V @ p))


def residuals(q: np.ndarray, T: np.ndarray, psi: float) -> float:
    T_q, psi_q = reference(q)
    pos = float(np.linalg.norm(T_q[:3, 3] - T[:3, 3]))
    ori = float(2 * np.arcsin(min(1.0, np.linalg.norm(T_q[:3, :3] - T[:3, :3]) / (2 * np.sqrt(2)))))
    return max(pos, ori, abs(float(np.angle(np.exp(1j * (psi_q - psi))))))


def property_check(n: int, rng: np.random.Generator) -> list[tuple[str, str, float]]:
    fast, pin = K1207(), K1207(backend="pinocchio")
    q = rng.uniform(-np.pi, np.pi, (n, 7))
    rows = []
    for name in ("fk", "jacobian", "elbow_angle", "elbow_jacobian"):
        a, b = getattr(fast, name)(q), getattr(pin, name)(q)
        d = np.abs(np.asarray(a) - np.asarray(b))
        rows.append(("property", f"{name} compiled vs pinocchio, max |diff|", float(np.nanmax(d))))
    return rows


def ik_check(n: int, rng: np.random.Generator, python_path: bool = False) -> list[tuple[str, str, float]]:
    """Honesty of ``arm.ik`` (compiled loop) or, with ``python_path``, of ``solve_ik`` (walks, folds)."""
    arm = K1207()
    q_star = rng.uniform(-np.pi, np.pi, (n, 7))
    rows = []
    for seeded in (True, False):
        dishonest = missed = 0
        worst_success = 0.0
        t0 = time.perf_counter()
        for q in q_star:
            T, psi = arm.fk(q), arm.elbow_angle(q)
            q0 = q + rng.normal(0.0, 0.4, 7) if seeded else None
            r = solve_ik(arm, T, psi, q0=q0) if python_path else arm.ik(T, psi, q0=q0)
            true = residuals(r.q, T, psi) if r.q is not None else np.inf
            if r.success:
                worst_success = max(worst_success, true)
                dishonest += true > TOL + ROUNDING
            else:
                missed += 1
                dishonest += true <= TOL - ROUNDING
        wall = time.perf_counter() - t0
        kind = ("solve_ik " if python_path else "arm.ik ") + ("seeded" if seeded else "unseeded")
        rows += [
            ("ik honesty", f"{kind}: dishonest results (success != residual <= tol)", float(dishonest)),
            ("ik honesty", f"{kind}: failures on reachable targets", float(missed)),
            ("ik honesty", f"{kind}: worst recomputed residual of a success", worst_success),
            ("ik honesty", f"{kind}: mean wall time per call [ms]", 1e3 * wall / n),
        ]
    return rows


def thread_check(n: int, rng: np.random.Generator) -> list[tuple[str, str, float]]:
    rows = []
    q = rng.uniform(-np.pi, np.pi, (n, 7))
    chunks = np.array_split(q, max(1, n // 50))
    for backend in ("compiled", "pinocchio"):
        arm = K1207() if backend == "compiled" else K1207(backend="pinocchio")

        def evaluate(chunk: np.ndarray, arm: K1207 = arm) -> list[np.ndarray]:
            return [np.asarray(getattr(arm, name)(chunk)) for name in QUANTITIES]

        single = [evaluate(c) for c in chunks]
        with ThreadPoolExecutor(4) as pool:
            shared = list(pool.map(evaluate, chunks))
        diff = sum(
            int(not np.array_equal(a, b, equal_nan=True))
            for s, t in zip(single, shared, strict=True)
            for a, b in zip(s, t, strict=True)
        )
        rows.append(
            ("threads", f"{backend}: chunks x quantities not bit-identical (of {len(chunks) * 4})", float(diff))
        )
        targets = [(arm.fk(x), float(arm.elbow_angle(x))) for x in q[: min(n, 200)]]

        def solve(t: tuple[np.ndarray, float], arm: K1207 = arm) -> np.ndarray:
            r = arm.ik(t[0], t[1])
            return np.append(r.q if r.q is not None else np.full(7, np.nan), float(r.success))

        single_ik = [solve(t) for t in targets]
        with ThreadPoolExecutor(4) as pool:
            shared_ik = list(pool.map(solve, targets))
        bad = sum(int(not np.array_equal(a, b, equal_nan=True)) for a, b in zip(single_ik, shared_ik, strict=True))
        rows.append(("threads", f"{backend}: ik results not bit-identical (of {len(targets)})", float(bad)))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="random q for the property and thread checks")
    parser.add_argument("--ik-n", type=int, default=200, help="random IK targets (each solved seeded and unseeded)")
    parser.add_argument("--py-n", type=int, default=20, help="random IK targets for the Python path solve_ik")
    parser.add_argument("--seed", type=int, default=1207)
    args = parser.parse_args()
    if min(args.n, args.ik_n, args.py_n) < 1:
        parser.error("--n, --ik-n and --py-n must be positive integers")
    rng = np.random.default_rng(args.seed)
    table = []
    checks = (
        ("property", lambda: property_check(args.n, rng)),
        ("ik honesty", lambda: ik_check(args.ik_n, rng)),
        ("ik honesty", lambda: ik_check(args.py_n, rng, python_path=True)),
        ("threads", lambda: thread_check(args.n, rng)),
    )
    for name, check in checks:
        t0 = time.perf_counter()
        table += check()
        table.append((name, "wall time of the check [s]", time.perf_counter() - t0))
    print(f"| check | quantity (n = {args.n}, ik-n = {args.ik_n}, seed {args.seed}) | value |")
    print("|---|---|---|")
    for check, what, value in table:
        print(f"| {check} | {what} | {value:.3g} |")


if __name__ == "__main__":
    main()
