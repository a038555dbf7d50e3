"""Benchmark of k1207's kinematics against Pinocchio on the K-1207, the Franka Panda and a random 7R URDF.

    python benchmarks/kinematics.py            # full run: N = 100 000, about 3 min on a loaded 2-core machine
    python benchmarks/kinematics.py --quick    # N = 20 000, fewer repeats, no start-up section
    python benchmarks/kinematics.py --json out.json   # also write every measured number

Prints Markdown: first the targets (met / not met), then the machine, then one table per section.
Every ratio is ours / Pinocchio (or a speed-up, Pinocchio / ours) measured in the same process
on the same Pinocchio model, interleaved repeat by repeat so that a burst of load from other
processes hits both sides; the table gives the median of the per-repeat ratios. Pinocchio's side
is its bare call (``computeJointJacobians`` + ``getJointJacobian``, or ``forwardKinematics``)
from Python, which returns less than ours does (no ψ, no [ω; v] reordering): the ratio is what a
Python caller pays for k1207 over the cheapest Pinocchio call, not a like-for-like cost.
"""

from __future__ import annotations

import argparse
import datetime
import json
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from k1207 import K1207, SEWArm, arms, dh, kernels
from k1207.kernels import _api, _structured, paper
from k1207.sew.base import G_SIZE

LWA = pin.LOCAL_WORLD_ALIGNED
SINGLE = ("fk", "jacobian", "elbow_angle", "elbow_jacobian", "augmented_jacobian")
BATCH = ("fk", "jacobian", "elbow_angle", "elbow_jacobian", "augmented_jacobian")
CHECK_TOL = 1e-9  # ours vs the Pinocchio evaluator on the timed inputs: a sanity check, not the tests' 1e-12


# -- machine and timing helpers --------------------------------------------------------------------


def _cpu() -> str:
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        return next(ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("model name"))
    except (OSError, StopIteration):
        return platform.processor() or "unknown CPU"


def cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def machine() -> dict[str, Any]:
    import numba

    return {
        "cpu": _cpu(),
        "cores": cores(),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "numba": numba.__version__,
        "k1207_threads": kernels._workers(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    }


def machine_line(m: dict[str, Any], load_end: list[float]) -> str:
    la = lambda v: "/".join(f"{x:.1f}" for x in v)  # noqa: E731
    return (
        f"{m['date']}; {m['cpu']}, {m['cores']} cores (k1207 batches use {m['k1207_threads']} threads); "
        f"load average (1/5/15 min) {la(m['load_average'])} at start, {la(load_end)} at end; "
        f"Python {m['python']}, numpy {m['numpy']}, pinocchio {m['pinocchio']}, numba {m['numba']}"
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


# -- the arms --------------------------------------------------------------------------------------


def random_chain_urdf(rng: np.random.Generator) -> str:
    """A 7R URDF with random joint placements (rpy and xyz) and random unit axes (none along x, y, z)."""
    links = "".join(f'<link name="l{i}"/>' for i in range(8))
    joints = ""
    for i in range(1, 8):
        xyz = " ".join(f"{v:.17g}" for v in rng.uniform(-0.3, 0.3, 3))
        rpy = " ".join(f"{v:.17g}" for v in rng.uniform(-np.pi, np.pi, 3))
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        joints += (
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{" ".join(f"{v:.17g}" for v in axis)}"/>'
            '<limit lower="-3.14" upper="3.14" effort="1" velocity="1"/></joint>'
        )
    return f'<robot name="random7r">{links}{joints}</robot>'


@dataclass
class Subject:
    """One arm, its Pinocchio-evaluated twin (for the result check) and Pinocchio on the same model."""

    name: str
    arm: SEWArm
    ref: SEWArm
    targets: dict[str, float] = field(default_factory=dict)  # quantity → target

    def __post_init__(self) -> None:
        assert self.arm.backend == "fast", f"{self.name}: the compiled kernels do not take this model"
        self.model = self.arm.model
        self.data = self.model.createData()
        self.joint = self.model.njoints - 1  # the last joint: the end effector's
        self.ee_frame = self.arm._ee_id

    def baseline(self, name: str, q: np.ndarray) -> tuple[Callable[[], object], str]:
        """Pinocchio's bare single call for ``name`` on this model, and its description."""
        m, d, j, f = self.model, self.data, self.joint, self.ee_frame
        if name == "fk":
            return (
                lambda: (pin.forwardKinematics(m, d, q), pin.updateFramePlacement(m, d, f).homogeneous),
                "forwardKinematics + updateFramePlacement(ee).homogeneous",
            )
        if name == "elbow_angle":
            return lambda: pin.forwardKinematics(m, d, q), "forwardKinematics"
        return (
            lambda: (pin.computeJointJacobians(m, d, q), pin.getJointJacobian(m, d, j, LWA)),
            "computeJointJacobians + getJointJacobian",
        )

    def baseline_loop(self, name: str, Q: np.ndarray) -> Callable[[], object]:
        """A Python loop of the bare call over the rows of Q (results not stored)."""
        m, d, j = self.model, self.data, self.joint
        if name in ("fk", "elbow_angle"):

            def fk_loop() -> None:
                for row in Q:
                    pin.forwardKinematics(m, d, row)

            return fk_loop

        def jacobian_loop() -> None:
            for row in Q:
                pin.computeJointJacobians(m, d, row)
                pin.getJointJacobian(m, d, j, LWA)

        return jacobian_loop


def subjects(tmp: Path) -> list[Subject]:
    path = tmp / "random7r.urdf"
    path.write_text(random_chain_urdf(np.random.default_rng(5)))
    frames = {"shoulder": "l1", "elbow": "l4", "wrist": "l7", "end_effector": "l7"}
    return [
        Subject(
            "K-1207",
            K1207(),
            K1207(backend="pinocchio"),
            {
                "augmented_jacobian": 1.0,
                "elbow_angle": 1.0,
                "batch augmented_jacobian": 10.0,
                "batch augmented_jacobian out": 10.0,
            },
        ),
        Subject(
            "Franka Panda",
            arms.panda(),
            arms.panda(evaluator="pinocchio"),
            {"augmented_jacobian": 2.0, "batch augmented_jacobian": 5.0, "batch augmented_jacobian out": 5.0},
        ),
        Subject(
            "random 7R URDF",
            SEWArm.from_urdf(path, **frames),
            SEWArm.from_urdf(path, evaluator="pinocchio", **frames),
            {"augmented_jacobian": 2.0, "batch augmented_jacobian": 5.0, "batch augmented_jacobian out": 5.0},
        ),
    ]


def _check(name: str, ours: Any, ref: Any, label: str) -> None:
    """The timed call gives the Pinocchio evaluator's numbers, or the comparison means nothing."""
    ours, ref = np.asarray(ours), np.asarray(ref)
    err = np.abs(np.nan_to_num(ours) - np.nan_to_num(ref)).max() if ours.size else 0.0
    if ours.shape != ref.shape or not np.array_equal(np.isnan(ours), np.isnan(ref)) or err > CHECK_TOL:
        raise AssertionError(f"{label}: {name} differs from the Pinocchio evaluator ({err:.1e})")


# -- sections ------------------------------------------------------------------------------------


def single_calls(s: Subject, number: int, repeat: int, results: dict[str, Any]) -> list[list[str]]:
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, 7)
    rows = []
    for name in SINGLE:
        fn = getattr(s.arm, name)
        _check(name, fn(q), getattr(s.ref, name)(q), s.name)
        theirs_fn, what = s.baseline(name, q)
        ours, theirs, ratio = compare(lambda f=fn: f(q), theirs_fn, number, repeat)
        results[f"single {name}"] = {"ratio": ratio, "ours_us": ours * 1e6, "pinocchio_us": theirs * 1e6}
        rows.append([s.name, f"`{name}(q)`", f"**{ratio:.2f}×**", us(ours), us(theirs), what])
    return rows


def batches(s: Subject, n: int, repeat: int, results: dict[str, Any]) -> list[list[str]]:
    Q = np.random.default_rng(8).uniform(-np.pi, np.pi, (n, 7))
    buffer = np.empty((n, 7, 7))
    s.arm.augmented_jacobian(Q, out=buffer)  # touched once, as a reused chunk buffer is

    def batch_call(name: str) -> Callable[[], object]:
        f = getattr(s.arm, name)
        return lambda: f(Q)

    cases = [(name, f"`{name}(Q)`", batch_call(name)) for name in BATCH]
    cases.append(
        (
            "augmented_jacobian out",
            "`augmented_jacobian(Q, out=buf)` (reused buffer)",
            lambda: s.arm.augmented_jacobian(Q, out=buffer),
        )
    )
    rows = []
    for key, label, fn in cases:
        name = key.split()[0]
        ours_result = fn()
        _check(name, np.asarray(ours_result)[:200], getattr(s.ref, name)(Q[:200]), s.name)
        loop = s.baseline_loop(name, Q)
        theirs_what = s.baseline(name, Q[0])[1]
        a, b = [], []
        for _ in range(repeat):
            a.append(per_call(fn, 1))
            b.append(per_call(loop, 1))
        speedup = statistics.median(y / x for x, y in zip(a, b, strict=True))
        ours, theirs = statistics.median(a), statistics.median(b)
        results[f"batch {key}"] = {
            "speedup": speedup,
            "ours_ns_per_row": ours / n * 1e9,
            "pinocchio_ns_per_row": theirs / n * 1e9,
        }
        per_row = [f"{ours / n * 1e9:.0f}", f"{theirs / n * 1e9:.0f}"]
        rows.append([s.name, label, f"**{speedup:.1f}×**", *per_row, f"loop of {theirs_what}"])
    return rows


def one_thread(s: Subject, n: int, repeat: int) -> float:
    """ns/row of the batch J^A kernel that ``augmented_jacobian(Q)`` runs (the structured one for
    the K-1207, streaming stores from STREAM_MIN_ROWS rows), on one thread into a touched buffer."""
    Q = np.random.default_rng(8).uniform(-np.pi, np.pi, (n, 7))
    ev = s.arm.evaluator
    out = np.zeros((n, 7, 7))
    none = np.empty((0, 8, 4, 4)), np.empty((0, 4, 4)), np.empty((0, G_SIZE)), np.empty((0, 7))
    stream = n >= _structured.STREAM_MIN_ROWS

    def run() -> None:
        if ev._structured:
            _structured.augmented_batch(Q, ev._prm, out, stream)
        else:
            _api.batch(Q, ev._prm, ev._ee, -1, kernels.AUGMENTED, none[0], none[1], out, none[2], none[3])

    run()
    return statistics.median(per_call(run, 1) for _ in range(repeat)) / n * 1e9


def memory_floor(n: int, repeat: int) -> float:
    """Seconds to allocate and write a fresh (n, 7, 7) float64 array (np.empty + fill), the output
    of a batch ``augmented_jacobian``, in ns per row (median). A Python loop of Pinocchio stores
    nothing, so this bounds the batch speed-up from above whatever the kernel costs."""
    runs = [per_call(lambda: np.empty((n, 7, 7)).fill(0.0), 1) for _ in range(repeat)]
    return statistics.median(runs) / n * 1e9


def targets_table(subs: list[Subject], results: dict[str, dict[str, Any]], n: int) -> str:
    rows = []
    for s in subs:
        r = results[s.name]
        for key, target in s.targets.items():
            if key.startswith("batch"):
                value = r[key]["speedup"]
                met = value >= target
                shown, goal = f"{value:.2f}× faster", f"≥ {target:g}× (N = 100 000)"
                if n != 100_000:
                    goal += f"; measured at N = {n}"
                label = (
                    "batch `augmented_jacobian(Q, out=buf)` (reused buffer) vs Python loop of J"
                    if key.endswith("out")
                    else "batch `augmented_jacobian(Q)` (new array) vs Python loop of J"
                )
            else:
                value = r[f"single {key}"]["ratio"]
                met = value <= target
                shown, goal = f"{value:.3f}×", f"≤ {target:g}×"
                base = "forwardKinematics" if key == "elbow_angle" else "J"
                label = f"single `{key}(q)` / Pinocchio {base}"
            rows.append([s.name, label, f"**{shown}**", goal, "met" if met else "**not met**"])
    return table(["arm", "measured", "value", "target", ""], rows)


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


def paper_claim(arm: K1207, n: int, number: int, repeat: int) -> str:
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
    m, d = arm.model, arm.model.createData()

    def pin_single() -> None:
        pin.computeJointJacobians(m, d, q)
        pin.getJointJacobian(m, d, 7, LWA)

    def pin_batch() -> None:
        for row in Q:
            pin.computeJointJacobians(m, d, row)
            pin.getJointJacobian(m, d, 7, LWA)

    ev = arm.evaluator
    prm_arm, ee = ev._prm, ev._ee
    none = np.empty((0, 8, 4, 4)), np.empty((0, 4, 4)), np.empty((0, G_SIZE)), np.empty((0, 7))
    routes = {
        "chain iteration, eq. (1) + (7) (our generic kernel, signed-permutation placements)": (
            lambda: _api.jacobian1(q, prm_arm, ee, -1, out1),
            lambda: _api.batch(Q, prm_arm, ee, -1, kernels.JACOBIAN, none[0], none[1], outN, none[2], none[3]),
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
    s_pin = b_pin = float("nan")
    for label, (single, batch) in routes.items():
        if single is not None:
            s_ours, s_pin, s_ratio = compare(single, pin_single, number, repeat)
            single_cells = [f"{s_ratio:.2f}×", us(s_ours)]
        else:
            single_cells = ["–", "–"]
        a, b = [], []
        for _ in range(3):
            a.append(per_call(batch, 1))
            b.append(per_call(pin_batch, 1))
        b_speedup = statistics.median(y / x for x, y in zip(a, b, strict=True))
        b_pin = statistics.median(b)
        rows.append([label, *single_cells, f"{b_speedup:.1f}×", f"{statistics.median(a) / n * 1e9:.0f}"])
    rows.append(["Pinocchio computeJointJacobians + getJointJacobian", "1", us(s_pin), "1", f"{b_pin / n * 1e9:.0f}"])
    return table(
        [
            "⁰J₇ computed by",
            "single: time / Pinocchio",
            "single µs (raw kernel call)",
            "batch (one thread): speed-up vs Pinocchio loop",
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
    parser.add_argument("--repeat", type=int, default=31, help="interleaved repeats for single calls (default 31)")
    parser.add_argument("--number", type=int, default=1000, help="calls per single-call timing (default 1000)")
    parser.add_argument("--batch-repeat", type=int, default=5, help="interleaved repeats for batches (default 5)")
    parser.add_argument("--quick", action="store_true", help="N = 20000, 11 × 300 single calls, 3 batch repeats")
    parser.add_argument("--no-cold", action="store_true", help="skip the empty-cache compile measurement")
    parser.add_argument("--no-startup", action="store_true", help="skip the start-up section (fresh interpreters)")
    parser.add_argument("--no-paper", action="store_true", help="skip the paper's 3J3-route comparison")
    parser.add_argument("--json", metavar="PATH", help="also write every number to PATH as JSON")
    args = parser.parse_args(argv)
    if args.quick:
        args.n, args.repeat, args.number, args.batch_repeat = 20_000, 11, 300, 3
        args.no_cold = args.no_startup = True
    t0 = time.perf_counter()
    info = machine()
    results: dict[str, dict[str, Any]] = {}
    single_rows: list[list[str]] = []
    batch_rows: list[list[str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        subs = subjects(Path(tmp))
        for s in subs:
            results[s.name] = {}
            single_rows += single_calls(s, args.number, args.repeat, results[s.name])
        for s in subs:
            batch_rows += batches(s, args.n, args.batch_repeat, results[s.name])
    floor_ns = memory_floor(args.n, args.batch_repeat)
    k_loop = results[subs[0].name]["batch augmented_jacobian"]["pinocchio_ns_per_row"]
    results["memory floor"] = {"ns_per_row": floor_ns, "max_speedup_k1207": k_loop / floor_ns}
    threads_rows = []
    for s in subs:
        single_ns = one_thread(s, args.n, args.batch_repeat)
        two = results[s.name]["batch augmented_jacobian out"]["ours_ns_per_row"]
        results[s.name]["batch augmented_jacobian one thread"] = {"ns_per_row": single_ns, "scaling": single_ns / two}
        threads_rows.append([s.name, f"{single_ns:.0f}", f"{two:.0f}", f"**{single_ns / two:.2f}×**"])
    load_end = [round(x, 2) for x in os.getloadavg()]
    sections = [
        "**Targets** (ratios measured in this process; medians of interleaved repeats)\n",
        targets_table(subs, results, args.n),
        "",
        f"Machine: {machine_line(info, load_end)}. The machine is shared with other users "
        + ("and was loaded during the run" if max(info["load_average"][0], load_end[0]) > 0.5 * cores() else "")
        + " (see the load average): every number is a median of interleaved repeats, and ratios move by "
        "±10–20 % from run to run.",
        "",
        f"**Single calls**: median of {args.repeat} interleaved repeats of {args.number} calls each; "
        "< 1× means k1207 is faster\n",
        table(
            ["arm", "call", "ours / Pinocchio", "ours µs", "Pinocchio µs", "Pinocchio call (same model)"], single_rows
        ),
        "",
        f"**Batches**, N = {args.n} random q: median of {args.batch_repeat} interleaved runs; speed-up = "
        f"Pinocchio loop time / ours (> 1× means k1207 is faster; k1207 splits a batch over {info['k1207_threads']} "
        "threads, the Python loop uses one core)\n",
        table(["arm", "call", "speed-up", "ours ns/row", "Pinocchio ns/row", "Pinocchio side"], batch_rows),
        "",
        f"Memory floor: allocating and writing a fresh (N, 7, 7) float64 array (`np.empty` + `fill`, the "
        f"output of a batch `augmented_jacobian`) takes {floor_ns:.0f} ns/row here, so against the K-1207's "
        f"Pinocchio loop ({k_loop:.0f} ns/row) no batch returning that array can be faster than "
        f"{k_loop / floor_ns:.1f}× on this machine, whatever the kernel costs; `out=` into a reused buffer "
        "skips it.",
        "",
        "**Both cores**: the batch J^A kernel (structured for the K-1207) on one thread into a touched buffer, "
        f"against "
        f"`augmented_jacobian(Q, out=buf)` split over {info['k1207_threads']} threads (N = {args.n})\n",
        table(["arm", "one thread ns/row", "split ns/row", "scaling"], threads_rows),
        "",
    ]
    print("\n".join(sections))
    if not args.no_paper:
        print(
            "**The paper's claim** (section 2.1, eqs. 11–16), K-1207: ⁰J₇ by the structured iteration "
            "and by the 3J3 route\n"
        )
        print(paper_claim(subs[0].arm, args.n, args.number, args.repeat), "\n")
    print(robotics_toolbox(subs[0].arm, args.number, args.repeat), "\n")
    if not args.no_startup:
        print("**Start-up costs**\n")
        print(startup_costs(not args.no_cold), "\n")
    elapsed = time.perf_counter() - t0
    print(f"(benchmark ran {elapsed:.0f} s)")
    if args.json:
        payload = {"machine": info, "load_average_end": load_end, "n": args.n, "results": results}
        payload["targets"] = {s.name: {k: {"target": t} for k, t in s.targets.items()} for s in subs}
        Path(args.json).write_text(json.dumps(payload, indent=2))


if __name__ == "__main__":
    main()
