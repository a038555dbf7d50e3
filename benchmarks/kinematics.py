"""Benchmark of k1207's kinematics against Pinocchio (and roboticstoolbox-python when installed).

    python benchmarks/kinematics.py            # full run, a few minutes on a loaded 2-core machine
    python benchmarks/kinematics.py --quick    # smaller N and fewer repeats, no cold-cache compile

Prints Markdown tables. Every ratio is ours / theirs measured in the same process, interleaved
repeat by repeat (so a burst of load from other processes hits both): single calls report the
median of the per-repeat ratios (< 1 means we are faster), batches the ratio of the best runs
(speed-up > 1 means we are faster).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from k1207 import K1207, dh, elbow, kernels
from k1207.kernels import _api, paper

LWA = pin.LOCAL_WORLD_ALIGNED
FUNCTIONS = ("fk", "link_transforms", "jacobian", "elbow_angle", "elbow_jacobian", "augmented_jacobian")


# -- machine and timing helpers --------------------------------------------------------------------


def machine() -> str:
    cpu = next(
        (
            ln.split(":", 1)[1].strip()
            for ln in Path("/proc/cpuinfo").read_text().splitlines()
            if ln.startswith("model name")
        ),
        platform.processor(),
    )
    blas = {k: v for k, v in os.environ.items() if k.startswith("OPENBLAS_")}
    import numba

    return (
        f"{os.cpu_count()} cores ({cpu}), load average {os.getloadavg()[0]:.1f}, Python {platform.python_version()}, "
        f"numpy {np.__version__}, pinocchio {pin.__version__}, numba {numba.__version__}"
        + (f", {blas}" if blas else "")
    )


def per_call(fn: Callable[[], object], number: int) -> float:
    """Seconds per call of fn, one timing of ``number`` calls."""
    return timeit.timeit(fn, number=number) / number


def compare(
    ours: Callable[[], object], theirs: Callable[[], object], number: int, repeat: int
) -> tuple[float, float, float]:
    """Interleaved repeats: (median s/call ours, median s/call theirs, median of per-repeat ratios ours/theirs)."""
    a, b = [], []
    for _ in range(repeat):
        a.append(per_call(ours, number))
        b.append(per_call(theirs, number))
    return statistics.median(a), statistics.median(b), statistics.median(x / y for x, y in zip(a, b, strict=True))


def best_of(ours: Callable[[], object], theirs: Callable[[], object], repeat: int) -> tuple[float, float, float]:
    """Interleaved single runs: (best s ours, best s theirs, best ours / best theirs), for batches."""
    a, b = [], []
    for _ in range(repeat):
        a.append(per_call(ours, 1))
        b.append(per_call(theirs, 1))
    return min(a), min(b), min(a) / min(b)


def python_seconds(code: str, env: dict[str, str] | None = None, repeat: int = 3) -> float:
    """Median over fresh interpreters of the seconds that ``code`` prints."""
    runs = []
    for _ in range(repeat):
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True, env={**os.environ, **(env or {})}
        )
        runs.append(float(out.stdout.split()[-1]))
    return statistics.median(runs)


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def us(seconds: float) -> str:
    return f"{seconds * 1e6:.2f}"


# -- Pinocchio doing the same work -------------------------------------------------------------


class PinocchioWork:
    """The same quantities from bare Pinocchio calls: single calls do the minimum the issue names;
    batches loop over rows in Python, store what they need, and do the ψ arithmetic vectorised."""

    def __init__(self, arm: K1207) -> None:
        self.model, self.data = arm.model, arm.data
        self.arm = arm

    # single calls: the baselines (no result extraction beyond getJointJacobian's array)
    def single(self, name: str, q: np.ndarray) -> Callable[[], object]:
        m, d = self.model, self.data
        if name == "fk":
            return lambda: (pin.forwardKinematics(m, d, q), d.oMi[7].homogeneous)
        if name == "link_transforms":
            return lambda: (pin.forwardKinematics(m, d, q), [d.oMi[j].homogeneous for j in range(1, 8)])
        if name == "elbow_angle":
            return lambda: pin.forwardKinematics(m, d, q)
        return lambda: (pin.computeJointJacobians(m, d, q), pin.getJointJacobian(m, d, 7, LWA))

    # batches
    def fk(self, Q: np.ndarray) -> np.ndarray:
        m, d = self.model, self.data
        out = np.empty((len(Q), 4, 4))
        for k, q in enumerate(Q):
            pin.forwardKinematics(m, d, q)
            out[k] = d.oMi[7].homogeneous
        return out

    def link_transforms(self, Q: np.ndarray) -> np.ndarray:
        m, d = self.model, self.data
        out = np.empty((len(Q), 8, 4, 4))
        out[:, 0] = np.eye(4)
        for k, q in enumerate(Q):
            pin.forwardKinematics(m, d, q)
            for j in range(1, 8):  # joint frame j is link frame j in the K-1207 URDF
                out[k, j] = d.oMi[j].homogeneous
        return out

    def jacobian(self, Q: np.ndarray) -> np.ndarray:
        m, d = self.model, self.data
        out = np.empty((len(Q), 6, 7))
        for k, q in enumerate(Q):
            pin.computeJointJacobians(m, d, q)
            out[k] = pin.getJointJacobian(m, d, 7, LWA)  # [v; ω]: not even reordered
        return out

    def _points(self, Q: np.ndarray, jacobians: bool) -> tuple[np.ndarray, ...]:
        m, d = self.model, self.data
        P = np.empty((len(Q), 3, 3))
        J7 = np.empty((len(Q), 6, 7)) if jacobians else None
        J4 = np.empty((len(Q), 3, 7)) if jacobians else None
        for k, q in enumerate(Q):
            if jacobians:
                pin.computeJointJacobians(m, d, q)
                J7[k] = pin.getJointJacobian(m, d, 7, LWA)
                J4[k] = pin.getJointJacobian(m, d, 4, LWA)[:3]
            else:
                pin.forwardKinematics(m, d, q)
            P[k, 0], P[k, 1], P[k, 2] = d.oMi[1].translation, d.oMi[4].translation, d.oMi[7].translation
        return P, J7, J4

    def _geometry(self, P: np.ndarray) -> elbow.ElbowGeometry:
        return elbow.elbow_geometry(P[:, 0], P[:, 1], P[:, 2], self.arm.vertical, self.arm.tolerances)

    def elbow_angle(self, Q: np.ndarray) -> np.ndarray:
        return self._geometry(self._points(Q, False)[0]).psi

    def elbow_jacobian(self, Q: np.ndarray) -> np.ndarray:
        P, J7, J4 = self._points(Q, True)
        return elbow.elbow_jacobian(self._geometry(P), np.zeros_like(J4), J4, J7[:, :3])  # S = O_1 is fixed

    def augmented_jacobian(self, Q: np.ndarray) -> np.ndarray:
        P, J7, J4 = self._points(Q, True)
        J_psi = elbow.elbow_jacobian(self._geometry(P), np.zeros_like(J4), J4, J7[:, :3])
        return np.concatenate((J7[:, 3:], J7[:, :3], J_psi[:, None]), axis=1)


# -- the paper's claim: a D-H iteration without the structure, compiled the same way ---------


def generic_iteration_kernel() -> Callable[..., None]:
    """^0J_7 from full 4×4 products of eq. (1)'s ^{i-1}T_i with cos α, sin α evaluated: no structure."""
    from numba import njit

    @njit(cache=True, error_model="numpy")
    def generic_j07(Q, table, out):
        T = np.empty((8, 4, 4))
        A = np.zeros((4, 4))
        for n in range(Q.shape[0]):
            T[0] = np.eye(4)
            for i in range(1, 8):
                alpha, a, d = table[i - 1, 0], table[i - 1, 1], table[i - 1, 2]
                ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(Q[n, i - 1]), np.sin(Q[n, i - 1])
                A[0, 0], A[0, 1], A[0, 2], A[0, 3] = ct, -st, 0.0, a
                A[1, 0], A[1, 1], A[1, 2], A[1, 3] = st * ca, ct * ca, -sa, -sa * d
                A[2, 0], A[2, 1], A[2, 2], A[2, 3] = st * sa, ct * sa, ca, ca * d
                A[3, 3] = 1.0
                for r in range(4):
                    for c in range(4):
                        acc = 0.0
                        for k in range(4):
                            acc += T[i - 1, r, k] * A[k, c]
                        T[i, r, c] = acc
            for i in range(1, 8):
                for j in range(3):
                    out[n, j, i - 1] = T[i, j, 2]
                px, py, pz = T[7, 0, 3] - T[i, 0, 3], T[7, 1, 3] - T[i, 1, 3], T[7, 2, 3] - T[i, 2, 3]
                zx, zy, zz = T[i, 0, 2], T[i, 1, 2], T[i, 2, 2]
                out[n, 3, i - 1] = zy * pz - zz * py
                out[n, 4, i - 1] = zz * px - zx * pz
                out[n, 5, i - 1] = zx * py - zy * px

    return generic_j07


# -- sections ------------------------------------------------------------------------------------


def startup_costs(cold: bool) -> str:
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {"PYTHONPATH": src}
    t = "import time; t = time.perf_counter(); {}; print(time.perf_counter() - t)"
    rows = [
        ["`import k1207` (numba not imported)", python_seconds(t.format("import k1207"), env)],
        ["`import numba`", python_seconds(t.format("import numba"), env)],
        [
            "`K1207(backend='pinocchio')` (after import)",
            python_seconds(
                "import k1207, time; t = time.perf_counter(); k1207.K1207(backend='pinocchio'); "
                "print(time.perf_counter() - t)",
                env,
            ),
        ],
        [
            "first `K1207()` in a process, warm numba cache (numba import + kernel load)",
            python_seconds(
                "import k1207, time; t = time.perf_counter(); k1207.K1207(); print(time.perf_counter() - t)", env
            ),
        ],
        [
            "later `K1207()` in the same process",
            python_seconds(
                "import k1207, time; k1207.K1207(); t = time.perf_counter(); k1207.K1207(); "
                "print(time.perf_counter() - t)",
                env,
            ),
        ],
        [
            "first call `augmented_jacobian(q)` after `K1207()`, warm cache",
            python_seconds(
                "import k1207, time, numpy as np; a = k1207.K1207(); q = np.full(7, 0.3); "
                "t = time.perf_counter(); a.augmented_jacobian(q); print(time.perf_counter() - t)",
                env,
            ),
        ],
    ]
    if cold:
        with tempfile.TemporaryDirectory() as cache:
            rows.append(
                [
                    "first `K1207()`, empty numba cache (compiles every kernel, writes the cache)",
                    python_seconds(
                        "import k1207, time; t = time.perf_counter(); k1207.K1207(); print(time.perf_counter() - t)",
                        {**env, "NUMBA_CACHE_DIR": cache},
                        repeat=1,
                    ),
                ]
            )
    return table(["what", "seconds (median of fresh interpreters)"], [[w, f"{s:.4f}"] for w, s in rows])


def single_calls(arm: K1207, pw: PinocchioWork, ref: K1207, number: int, repeat: int) -> str:
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, 7)
    baseline = {
        "fk": "forwardKinematics + oMi[7].homogeneous",
        "link_transforms": "forwardKinematics + oMi[1…7].homogeneous",
        "elbow_angle": "forwardKinematics",
        "jacobian": "computeJointJacobians + getJointJacobian",
        "elbow_jacobian": "computeJointJacobians + getJointJacobian",
        "augmented_jacobian": "computeJointJacobians + getJointJacobian",
    }
    rows = []
    for name in FUNCTIONS:
        ours_fn = getattr(arm, name)
        ours, theirs, ratio = compare(lambda f=ours_fn: f(q), pw.single(name, q), number, repeat)
        ref_fn = getattr(ref, name)
        ref_t = statistics.median(per_call(lambda f=ref_fn: f(q), max(1, number // 200)) for _ in range(3))
        rows.append([f"`{name}`", f"**{ratio:.2f}×**", us(ours), us(theirs), baseline[name], us(ref_t)])
    return table(
        ["function", "ours / Pinocchio", "ours µs", "Pinocchio µs", "Pinocchio call(s)", "backend='pinocchio' µs"], rows
    )


def batches(arm: K1207, pw: PinocchioWork, n: int, repeat: int) -> str:
    Q = np.random.default_rng(8).uniform(-np.pi, np.pi, (n, 7))
    rows = []
    for name in FUNCTIONS:
        ours_fn, theirs_fn = getattr(arm, name), getattr(pw, name)
        ours, theirs, ratio = best_of(lambda f=ours_fn: f(Q), lambda f=theirs_fn: f(Q), repeat)
        a, b = ours_fn(Q), theirs_fn(Q)  # same numbers, or the comparison means nothing
        if name == "jacobian":
            b = np.concatenate((b[:, 3:], b[:, :3]), axis=1)
        assert np.allclose(a, b, atol=1e-9, equal_nan=True), name
        rows.append(
            [
                f"`{name}`",
                f"**{1 / ratio:.1f}×**",
                f"{ours / n * 1e9:.0f}",
                f"{theirs / n * 1e9:.0f}",
                f"{n / ours / 1e6:.2f}",
            ]
        )
    return table(
        ["function", "speed-up vs Pinocchio loop", "ours ns/row", "Pinocchio loop ns/row", "ours Mrows/s"], rows
    )


def paper_claim(arm: K1207, pw: PinocchioWork, n: int, number: int, repeat: int) -> str:
    prm = paper.pack(dh.dh_table(arm.zero_offset))
    table_si = dh.dh_table(arm.zero_offset)
    generic = generic_iteration_kernel()
    q = np.random.default_rng(9).uniform(-np.pi, np.pi, 7)
    Q = np.random.default_rng(10).uniform(-np.pi, np.pi, (n, 7))
    out1, outN = np.empty((6, 7)), np.empty((n, 6, 7))
    q1 = q[None].copy()
    out11 = np.empty((1, 6, 7))
    generic(q1, table_si, out11)
    paper.j07_route1(q, prm, out1)
    paper.j07_route_batch(Q[:10], prm, outN[:10])
    ref = arm.jacobian(Q)
    generic(Q, table_si, outN)
    assert np.abs(outN - ref).max() < 1e-12
    paper.j07_route_batch(Q, prm, outN)
    assert np.abs(outN - ref).max() < 1e-12
    pin_single = pw.single("jacobian", q)
    m, d = pw.model, pw.data
    empty = np.empty((0, 4, 4)), np.empty((0, 6, 7))

    def pin_batch() -> None:
        for row in Q:
            pin.computeJointJacobians(m, d, row)
            pin.getJointJacobian(m, d, 7, LWA)

    what = kernels.JACOBIAN
    routes = {
        "chain iteration, eq. (1) + (7) (our generic kernel, signed-permutation placements)": (
            lambda: _api.jacobian1(q, arm.evaluator._prm, 11, -1, out1),
            lambda: _api.batch(
                Q,
                arm.evaluator._prm,
                11,
                -1,
                what,
                np.empty((0, 8, 4, 4)),
                empty[0],
                outN,
                np.empty((0, 36)),
                np.empty((0, 7)),
            ),
        ),
        "3J3 route: eq. (12), shift by ³P₇ (eq. 8), rotate by ⁰R₃ (eq. 15)": (
            lambda: paper.j07_route1(q, prm, out1),
            lambda: paper.j07_route_batch(Q, prm, outN),
        ),
        "generic D-H iteration: full 4×4 products, same compiler": (
            lambda: generic(q1, table_si, out11),
            lambda: generic(Q, table_si, outN),
        ),
        "numpy reference iteration `dh.reference_jacobian` (batch only)": (
            None,
            lambda: dh.reference_jacobian(Q, 7, 0, arm.zero_offset),
        ),
    }
    rows = []
    for label, (single, batch) in routes.items():
        if single is not None:
            s_ours, s_pin, s_ratio = compare(single, pin_single, number, repeat)
            single_cells = [f"{s_ratio:.2f}×", us(s_ours)]
        else:
            single_cells = ["–", "–"]
        b_ours, b_pin, b_ratio = best_of(batch, pin_batch, 5)
        rows.append([label, *single_cells, f"{1 / b_ratio:.1f}×", f"{b_ours / n * 1e9:.0f}"])
    rows.append(["Pinocchio computeJointJacobians + getJointJacobian", "1", us(s_pin), "1", f"{b_pin / n * 1e9:.0f}"])
    return table(
        [
            "⁰J₇ computed by",
            "single: time / Pinocchio",
            "single µs (raw kernel call)",
            "batch: speed-up vs Pinocchio loop",
            "batch ns/row",
        ],
        rows,
    )


def robotics_toolbox(arm: K1207, number: int, repeat: int) -> str:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import roboticstoolbox as rtb
    except ImportError:
        return "roboticstoolbox-python is not installed (`pip install roboticstoolbox-python`): comparison skipped."
    links = [rtb.RevoluteMDH(alpha=al, a=a, d=d) for al, a, d in dh.dh_table(arm.zero_offset)]
    ets = rtb.DHRobot(links, name="K-1207").ets()  # the ETS form has rtb's compiled fkine/jacob0
    q = np.random.default_rng(11).uniform(-np.pi, np.pi, 7)
    assert np.abs(ets.fkine(q).A - arm.fk(q)).max() < 1e-12
    J = ets.jacob0(q)
    assert np.abs(np.vstack((J[3:], J[:3])) - arm.jacobian(q)).max() < 1e-12
    rows = []
    for ours_fn, theirs_fn, label in (
        (lambda: arm.fk(q), lambda: ets.fkine(q), "`fk` vs `ETS.fkine`"),
        (lambda: arm.jacobian(q), lambda: ets.jacob0(q), "`jacobian` vs `ETS.jacob0`"),
    ):
        ours, theirs, ratio = compare(ours_fn, theirs_fn, max(1, number // 10), repeat)
        rows.append([label, f"**{ratio:.3f}×**", us(ours), us(theirs)])
    return table(
        ["single call (roboticstoolbox-python " + rtb.__version__ + ")", "ours / rtb", "ours µs", "rtb µs"], rows
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000, help="batch size (default 100000)")
    parser.add_argument("--repeat", type=int, default=15, help="interleaved repeats for single calls (default 15)")
    parser.add_argument("--number", type=int, default=5000, help="calls per single-call timing (default 5000)")
    parser.add_argument("--quick", action="store_true", help="N = 10000, 5 repeats, no cold-cache compile")
    parser.add_argument("--no-cold", action="store_true", help="skip the empty-cache compile measurement")
    args = parser.parse_args(argv)
    if args.quick:
        args.n, args.repeat, args.number, args.no_cold = 10_000, 5, 1000, True
    t0 = time.perf_counter()
    arm, ref = K1207(), K1207(backend="pinocchio")
    pw = PinocchioWork(arm)
    print(f"Machine: {machine()}\n")
    print(f"Single calls: median of {args.repeat} interleaved repeats of {args.number} calls each\n")
    print(single_calls(arm, pw, ref, args.number, args.repeat), "\n")
    print(f"Batches, N = {args.n} random q: best of 5 interleaved runs each\n")
    print(batches(arm, pw, args.n, 5), "\n")
    print("The paper's claim (section 2.1, eqs. 11-16): ⁰J₇ by the structured iteration and by the 3J3 route\n")
    print(paper_claim(arm, pw, args.n, args.number, args.repeat), "\n")
    print(robotics_toolbox(arm, args.number, args.repeat), "\n")
    print("Start-up costs\n")
    print(startup_costs(not args.no_cold), "\n")
    print(f"(benchmark ran {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
