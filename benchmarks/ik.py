"""IK benchmark: ours (pose and ψ) vs Pinocchio's CLIK loop and roboticstoolbox's ik_LM / ik_NR (pose only).

    python benchmarks/ik.py [--n 200] [--arm k1207|panda|both] [--zero-offset] [--seed 1207] [--json]

Per arm (the K-1207, and the Franka Panda of example-robot-data with its joint limits): n random
configurations q* uniform inside the joint limits give the targets (0T_ee(q*), ψ(q*)); every solver
gets the same targets, seeded (q* + N(0, 0.4 rad), clipped into the limits) and unseeded. Success is
recomputed here for every solver, from the returned q alone, with an independent forward kinematics
(the K-1207: the reference D-H iteration k1207.dh; the Panda: a Pinocchio model loaded separately,
no k1207 code) and ψ from eq. 6 written out here: every pose residual (position m, orientation
rad) ≤ TOL = 1e-12 and the joint limits respected; for ours also |ψ − ψ_t| ≤ TOL. Joints with a
range of 2π (the K-1207's ±π) are wrapped into it before the check.

Solvers (the baselines solve the pose only: none takes ψ):
  * ours: ``arm.ik(T, psi, q0=seed)``, ``arm.ik(T, psi)``;
  * Pinocchio's CLIK example loop (examples/inverse-kinematics.py: log6 error, Jlog6, damped
    pseudo-inverse, DT = 0.1, damp = 1e-12, IT_MAX = 1000) in Python, with eps = TOL; unseeded it
    starts at the neutral configuration (as the example does);
  * roboticstoolbox-python's C++ ``ik_LM`` / ``ik_NR`` on an ETS built from the same URDF, with
    tol = TOL²/2 (their E = ½ eᵀe) and their defaults otherwise (ilimit 30, slimit 100: random
    restarts; joint limits enforced for the Panda, the K-1207 wrapped into ±π afterwards); and
    ``ik_LM`` at its default tol = 1e-6 for reference (its success then counted at that tol).

Times are medians and p99 over targets of one call each, in one process (noisy on a shared machine:
compare ratios); each solver runs its targets back to back and its results are checked afterwards
(``--check-between`` checks each result right after its solve instead, so that every solve starts
with caches the check evicted). Also: the time to fail on impossible targets (median of 3), the
first call on a new arm (construction and the first solve, timed apart) in this process and in
three new processes, and the closest seed-table entry to any target.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

TOL = 1e-12
# --check-between: run the independent check after every solve, inside the timed loop's iterations
# (not inside a timed call): the caches are then cold for every solve, which slows ours about 2.5×
CHECK_BETWEEN = False
SEED_SIGMA = 0.4  # rad
SAMPLE_Q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])

Array = np.ndarray


# -- arms and their independent forward kinematics ---------------------------------------------------


class Bench:
    """One arm: our SEWArm, the independent FK, the limits, and the baselines' models."""

    def __init__(self, name: str, zero_offset: bool = False) -> None:
        self.name = name
        self.zero_offset = zero_offset
        if name == "k1207":
            from k1207 import K1207
            from k1207.urdf import urdf_text

            self.make_arm: Callable[[], Any] = lambda: K1207(zero_offset=zero_offset)
            self.urdf_text = urdf_text(zero_offset)
            self.urdf_path = os.path.abspath("urdf/k1207.urdf") if not zero_offset else None
            self.ee, self.sew_links = "link_7", ("link_1", "link_4", "link_7")
            self.locked: tuple[str, ...] = ()
        else:
            from k1207 import arms

            self.make_arm = arms.panda
            self.urdf_path = str(arms.panda_urdf_path())
            with open(self.urdf_path, encoding="utf-8") as fh:
                self.urdf_text = fh.read()
            self.ee, self.sew_links = "panda_hand_tcp", ("panda_link1", "panda_link4", "panda_link7")
            self.locked = tuple(arms.PANDA_FINGER_JOINTS)
        self.arm = self.make_arm()
        model = pin.buildModelFromXML(self.urdf_text)
        if self.locked:
            model = pin.buildReducedModel(model, [model.getJointId(j) for j in self.locked], pin.neutral(model))
        self.model, self.data = model, model.createData()
        self.fid = model.getFrameId(self.ee)
        self.lower = np.array(model.lowerPositionLimit)
        self.upper = np.array(model.upperPositionLimit)
        self.wrap = self.upper - self.lower >= 2 * np.pi - 1e-9

    # independent FK: the reference D-H iteration (K-1207) or a separately loaded Pinocchio model (Panda)
    def pose_and_sew(self, q: Array) -> tuple[Array, Array, Array, Array]:
        if self.name == "k1207":
            from k1207.dh import link_transforms

            F = link_transforms(q, self.zero_offset)
            return F[7], F[1, :3, 3], F[4, :3, 3], F[7, :3, 3]
        pin.framesForwardKinematics(self.model, self.data, q)
        S, E, W = (self.data.oMf[self.model.getFrameId(n)].translation.copy() for n in self.sew_links)
        return self.data.oMf[self.fid].homogeneous.copy(), S, E, W

    def psi(self, S: Array, E: Array, W: Array) -> float:
        """ψ of eq. 6 with V̂ = +z: the angle of E about SW from the plane of SW and V̂."""
        w_hat = (W - S) / np.linalg.norm(W - S)
        p = (E - S) - w_hat * (w_hat @ (E - S))
        return float(np.arctan2(w_hat @ np.cross((0.0, 0.0, 1.0), p), p[2]))

    def in_limits(self, q: Array) -> Array:
        q = q.copy()
        q[self.wrap] = self.lower[self.wrap] + np.mod(q[self.wrap] - self.lower[self.wrap], 2 * np.pi)
        return q

    def errors(self, q: Array | None, T: Array, psi: float | None) -> float:
        """max residual (m, rad) of q for (T, ψ), inf outside the joint limits or without q."""
        if q is None or not np.all(np.isfinite(q)):
            return math.inf
        q = self.in_limits(np.asarray(q, dtype=float))
        if np.any(q < self.lower) or np.any(q > self.upper):
            return math.inf
        F, S, E, W = self.pose_and_sew(q)
        pos = float(np.linalg.norm(F[:3, 3] - T[:3, 3]))
        ori = float(2 * np.arcsin(min(1.0, np.linalg.norm(F[:3, :3] - T[:3, :3]) / (2 * np.sqrt(2)))))
        out = max(pos, ori)
        if psi is not None:
            out = max(out, abs(math.remainder(self.psi(S, E, W) - psi, 2 * math.pi)))
        return out

    def targets(self, n: int, seed: int) -> tuple[Array, Array, Array, Array]:
        rng = np.random.default_rng(seed)
        lo = np.where(self.wrap, -np.pi, self.lower)
        hi = np.where(self.wrap, np.pi, self.upper)
        q_star = rng.uniform(lo, hi, (4 * n, 7))
        st = self.arm.state(q_star)
        keep = np.flatnonzero(np.isfinite(st.elbow.psi))[:n]
        q_star = q_star[keep]
        seeds = np.clip(q_star + rng.normal(0.0, SEED_SIGMA, q_star.shape), lo, hi)
        return q_star, st.end_effector[keep], st.elbow.psi[keep], seeds


# -- the baselines --------------------------------------------------------------------------------------


def clik(model: pin.Model, data: pin.Data, fid: int, T: Array, q0: Array | None) -> Array | None:
    """Pinocchio's CLIK example loop (examples/inverse-kinematics.py) on a frame, eps = TOL."""
    oMdes = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
    q = pin.neutral(model) if q0 is None else q0.copy()
    eps, it_max, dt, damp = TOL, 1000, 1e-1, 1e-12
    for _ in range(it_max + 1):
        pin.framesForwardKinematics(model, data, q)
        iMd = data.oMf[fid].actInv(oMdes)
        err = pin.log(iMd).vector  # in the frame
        if np.linalg.norm(err) < eps:
            return q
        J = pin.computeFrameJacobian(model, data, q, fid)  # in the frame (LOCAL)
        J = -pin.Jlog6(iMd.inverse()) @ J
        v = -J.T @ np.linalg.solve(J @ J.T + damp * np.eye(6), err)
        q = pin.integrate(model, q, v * dt)
    return None


def rtb_ets(bench: Bench) -> Any:
    """roboticstoolbox ETS of the chain base → end effector, from the arm's URDF (meshes stripped)."""
    import io

    from roboticstoolbox import Robot
    from roboticstoolbox.models.URDF.URDFRobot import URDF_file

    def strip(text: str) -> str:
        return re.sub(r"<(visual|collision)\b.*?</\1>", "", text, flags=re.S)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        source = bench.urdf_path if bench.urdf_path is not None else io.StringIO(bench.urdf_text)
        elinks, name, *_ = URDF_file(source, patch=strip)
        robot = Robot(elinks, name=name)
    return robot.ets(end=bench.ee)


def rtb_solver(ets: Any, method: str, tol: float, limits: bool) -> Callable[[Array, Array | None], Array | None]:
    def solve(T: Array, q0: Array | None) -> Array | None:
        sol = getattr(ets, method)(T, q0=q0, tol=tol, joint_limits=limits)
        return np.array(sol.q, dtype=float) if sol.success else None

    return solve


# -- the run --------------------------------------------------------------------------------------------


def _stats(times: list[float], cpu: list[float], errs: list[float], tol: float) -> dict[str, float]:
    t = np.array(times) * 1e6
    c = np.array(cpu) * 1e6
    e = np.array(errs)
    ok = e <= tol
    return {
        "success_rate": float(ok.mean()),
        "failures": int((~ok).sum()),
        "worst_residual": float(e[ok].max()) if ok.any() else math.inf,
        "median_us": float(np.median(t)),
        "p99_us": float(np.percentile(t, 99)),
        "cpu_median_us": float(np.median(c)),
        "cpu_p99_us": float(np.percentile(c, 99)),
    }


Solver = Callable[[Array, float, Array | None], Array | None]


def _pose_only(f: Callable[[Array, Array | None], Array | None]) -> Solver:
    return lambda T, psi, q0: f(T, q0)


def _warm_up(seconds: float = 0.3) -> None:
    """Keep the core busy before a timed pass: after an idle moment (file reading, a sleep) this VM's
    core runs the next few thousand short calls up to 2× slower (20 µs solves measured at 40–50 µs)."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def run_arm(bench: Bench, n: int, seed: int, baselines: bool = True) -> dict[str, Any]:
    _, Ts, psis, seeds = bench.targets(n, seed)
    arm = bench.arm
    solvers: dict[str, tuple[Callable[[Array, float, Array | None], Array | None], bool, float]] = {}

    def ours(T: Array, psi: float, q0: Array | None) -> Array | None:
        r = arm.ik(T, psi) if q0 is None else arm.ik(T, psi, q0=q0)
        return r.q if r.success else None

    solvers["ours (pose + psi)"] = (ours, True, TOL)
    if baselines:
        model, data = bench.model, bench.model.createData()
        solvers["pinocchio CLIK loop (Python)"] = (lambda T, psi, q0: clik(model, data, bench.fid, T, q0), False, TOL)
        try:
            ets = rtb_ets(bench)
        except Exception as exc:  # a missing optional baseline is reported, not fatal
            print(f"roboticstoolbox unavailable: {exc!r}")
        else:
            limits = not bool(np.all(bench.wrap))
            for method in ("ik_LM", "ik_NR"):
                strict = rtb_solver(ets, method, TOL * TOL / 2, limits)
                solvers[f"rtb {method} (C++)"] = (_pose_only(strict), False, TOL)
            loose = rtb_solver(ets, "ik_LM", 1e-6, limits)
            solvers["rtb ik_LM, its default tol 1e-6"] = (_pose_only(loose), False, 1e-3)
    out: dict[str, Any] = {"arm": repr(arm), "targets": len(Ts), "modes": {}}
    from k1207.ik import native

    for mode in ("seeded", "unseeded"):
        rows = {}
        for name, (solve, with_psi, tol) in solvers.items():
            times, cpu, found = [], [], []
            fallbacks = native.FALLBACKS[0]
            _warm_up()
            for i in range(len(Ts)):  # the solves back to back; checked afterwards (see CHECK_BETWEEN)
                q0 = seeds[i] if mode == "seeded" else None
                t0 = time.perf_counter()
                q = solve(Ts[i], float(psis[i]), q0)
                times.append(time.perf_counter() - t0)
                found.append(q)
                if CHECK_BETWEEN:
                    bench.errors(q, Ts[i], float(psis[i]))
            # CPU time in a pass of its own: reading the thread clock is a system call, which leaves the
            # caches and branch predictors cold for the solve after it (+10–20 µs on a 20 µs solve here)
            for i in range(len(Ts)):
                q0 = seeds[i] if mode == "seeded" else None
                c0 = time.thread_time()
                solve(Ts[i], float(psis[i]), q0)
                cpu.append(time.thread_time() - c0)
            errs = [bench.errors(q, Ts[i], float(psis[i]) if with_psi else None) for i, q in enumerate(found)]
            rows[name] = _stats(times, cpu, errs, tol) | {"tol": tol}
            if name.startswith("ours"):
                rows[name]["python_fallbacks"] = native.FALLBACKS[0] - fallbacks
        out["modes"][mode] = rows
    out["failure"] = failure_times(bench, solvers)
    out["batch"] = batch_times(bench, Ts, psis, seeds)
    return out


def batch_times(bench: Bench, Ts: Array, psis: Array, seeds: Array) -> dict[str, float]:
    """Seconds for all targets: one ``arm.ik(Ts, psis[, q0s])`` batch (thread pool) vs a loop of single calls."""
    arm = bench.arm
    out = {}
    for mode, q0s in (("seeded", seeds), ("unseeded", None)):
        t0 = time.perf_counter()
        for i in range(len(Ts)):
            arm.ik(Ts[i], psis[i], q0=None if q0s is None else q0s[i])
        out[f"{mode}: loop of single calls"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        batch = arm.ik(Ts, psis, q0s=q0s)
        out[f"{mode}: one batch call"] = time.perf_counter() - t0
        out[f"{mode}: batch success rate"] = float(batch.success.mean())
    return out


def impossible_targets(bench: Bench) -> dict[str, tuple[Array, float]]:
    """Targets without a solution: a position far beyond reach, and a ψ the limited self-motion lacks."""
    arm = bench.arm
    T = arm.fk(SAMPLE_Q if bench.name == "k1207" else np.array([0.3, -0.6, 0.4, -1.2, -0.5, 1.7, 0.2]))
    far = T.copy()
    far[:3, 3] = 1.5 * np.array([0.6, 0.0, 0.8])
    return {"position 1.5 m from the base": (far, 0.3)}


def ours_only_failures(bench: Bench) -> dict[str, tuple[Any, Array, float]]:
    """Targets only ours can be given (they involve ψ or need the wrist check): (arm, T, ψ)."""
    from k1207 import SEWArm

    arm = bench.arm
    cases: dict[str, tuple[Any, Array, float]] = {}
    if bench.name == "k1207" and not bench.zero_offset:
        from k1207.robot import LINK_FRAMES

        model = pin.buildModelFromXML(bench.urdf_text)
        model.lowerPositionLimit, model.upperPositionLimit = SAMPLE_Q - 0.3, SAMPLE_Q + 0.3
        limited = SEWArm(
            model, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7", link_frames=LINK_FRAMES
        )
        cases["psi + pi with joint limits q* +- 0.3 rad"] = (
            limited,
            limited.fk(SAMPLE_Q),
            limited.elbow_angle(SAMPLE_Q) + np.pi,
        )
    if bench.name == "panda":
        from k1207.ik.reach import FAST_DIRECTIONS, FAST_GRID, wrist_interval

        origin, _, w_hi, offset = wrist_interval(arm, FAST_GRID, FAST_DIRECTIONS)
        T = np.eye(4)
        T[:3, :3] = pin.exp3(np.array([0.0, -np.pi / 2, 0.0]))
        T[:3, 3] = origin + (w_hi + 0.5 * float(np.linalg.norm(offset))) * np.array([1.0, 0.0, 0.0])
        cases["hand pointing back at the base at full reach"] = (arm, T, 0.0)
    return cases


def failure_times(bench: Bench, solvers: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for case, (arm, T, psi) in ours_only_failures(bench).items():
        arm.ik(T, psi)  # the arm's first call (its tables) is timed in first_calls, not here
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            r = arm.ik(T, psi)
            times.append(time.perf_counter() - t0)
        out[f"{case}: ours (pose + psi)"] = {"median_ms": 1e3 * float(np.median(times)), "solved": r.success}
        out[f"{case}: ours, reason"] = r.reason
    for case, (T, psi) in impossible_targets(bench).items():
        for name, (solve, _, _) in solvers.items():
            times = []
            for _ in range(3):
                t0 = time.perf_counter()
                q = solve(T, psi, None)
                times.append(time.perf_counter() - t0)
            out[f"{case}: {name}"] = {"median_ms": 1e3 * float(np.median(times)), "solved": q is not None}
        r = bench.arm.ik(T, psi)
        out[f"{case}: ours, reason"] = r.reason
    return out


def first_calls(bench: Bench) -> dict[str, float]:
    """Seconds: construction of a new arm and its first ``ik`` call (no seed), then the baselines'."""
    q = SAMPLE_Q if bench.name == "k1207" else np.array([0.3, -0.6, 0.4, -1.2, -0.5, 1.7, 0.2])
    T, psi = bench.arm.fk(q), bench.arm.elbow_angle(q)
    out = {}
    t0 = time.perf_counter()
    arm = bench.make_arm()
    out["ours: construct the arm"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    arm.ik(T, psi)
    out["ours: first ik (no seed)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    arm.ik(T, psi)
    out["ours: second ik (no seed)"] = time.perf_counter() - t0
    try:
        import roboticstoolbox  # noqa: F401  (imported before the clock starts)

        t0 = time.perf_counter()
        ets = rtb_ets(bench)
        out["rtb: build the ETS from the URDF"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        ets.ik_LM(T, tol=TOL * TOL / 2)
        out["rtb: first ik_LM (no seed)"] = time.perf_counter() - t0
    except Exception:  # roboticstoolbox missing or unable to read the URDF: no baseline
        pass
    return out


FRESH_PROCESS = """
import time
t0 = time.perf_counter()
import numpy as np
import k1207
from k1207 import arms
t1 = time.perf_counter()
arm = {make}
t2 = time.perf_counter()
q = np.array({q})
r = arm.ik(arm.fk(q), arm.elbow_angle(q))
t3 = time.perf_counter()
r2 = arm.ik(arm.fk(q + 0.1), arm.elbow_angle(q + 0.1))
t4 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2, t4 - t3, r.success and r2.success)
"""


def fresh_process_first_calls(bench: Bench, runs: int = 3) -> dict[str, list[float]]:
    """Seconds in a new Python process (``runs`` times): import, construction, first and second ``ik``.

    The first ``ik`` includes the arm's reach bounds and seed table and numba's loading of the
    compiled IK from its disk cache (once per process); construction includes the kernels of the
    forward kinematics (also loaded once per process).
    """
    import subprocess
    import sys

    make = f"k1207.K1207(zero_offset={bench.zero_offset!r})" if bench.name == "k1207" else "arms.panda()"
    q = SAMPLE_Q if bench.name == "k1207" else np.array([0.3, -0.6, 0.4, -1.2, -0.5, 1.7, 0.2])
    code = FRESH_PROCESS.format(make=make, q=q.tolist())
    out: dict[str, list[float]] = {k: [] for k in ("import k1207", "construct the arm", "first ik", "second ik")}
    for _ in range(runs):
        line = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        values = line.split()
        if values[-1] != "True":
            raise RuntimeError(f"the fresh-process solve failed: {line}")
        for key, value in zip(out, values[:4], strict=True):
            out[key].append(float(value))
    return out


def table_distance(bench: Bench, q_star: Array) -> float:
    """Smallest max-norm joint distance (rad, wrapped joints mod 2π) from a target q* to a seed-table entry.

    A guard for the benchmark itself: targets drawn from the table's own random stream would make
    unseeded solves trivial.
    """
    from k1207.ik import native

    data = native._arm_ik(bench.arm)
    table = data.table()[:7].T
    best = math.inf
    for chunk in np.array_split(q_star, max(1, len(q_star) // 50)):
        d = np.abs(chunk[:, None, :] - table[None, :, :])
        d[..., bench.wrap] = np.abs(np.remainder(d[..., bench.wrap] + np.pi, 2 * np.pi) - np.pi)
        best = min(best, float(np.min(np.max(d, axis=2))))
    return best


def markdown(res: dict[str, Any]) -> str:
    """The result as the Markdown tables of docs/ik-benchmark.md (ratios first)."""
    lines = [f"Machine: {res['machine']}.", ""]
    for r in res["arms"].values():
        lines += [f"**{r['arm']}**, {r['targets']} targets", ""]
        lines += [
            "| mode | solver | time / ours (median) | CPU time / ours (median) | success | worst residual | "
            "median | p99 | CPU median | CPU p99 |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for mode, rows in r["modes"].items():
            ours = rows["ours (pose + psi)"]
            for solver, m in rows.items():
                lines.append(
                    f"| {mode} | {solver} | {m['median_us'] / ours['median_us']:.2f} | "
                    f"{m['cpu_median_us'] / ours['cpu_median_us']:.2f} | {100 * m['success_rate']:.2f} % | "
                    f"{m['worst_residual']:.1e} | {m['median_us']:.1f} µs | {m['p99_us']:.0f} µs | "
                    f"{m['cpu_median_us']:.1f} µs | {m['cpu_p99_us']:.0f} µs |"
                )
        lines += ["", "| impossible target | solver | median time | solved |", "|---|---|---:|---|"]
        for case, m in r["failure"].items():
            if isinstance(m, str):
                continue
            target, solver = case.split(": ", 1)
            lines.append(f"| {target} | {solver} | {m['median_ms']:.2f} ms | {m['solved']} |")
        lines += [""] + [f"- reason ({k.split(':')[0]}): {v}" for k, v in r["failure"].items() if isinstance(v, str)]
        lines += ["", "| batch, all targets | seconds |", "|---|---:|"]
        lines += [f"| {k} | {v:.3f} |" for k, v in r["batch"].items()]
        lines += ["", "| first call on a new arm | ms |", "|---|---:|"]
        lines += [f"| {k} | {1e3 * v:.1f} |" for k, v in r["first_call_s"].items()]
        fresh = r.get("fresh_process_s", {})
        if fresh:
            lines += ["", f"| new process ({len(next(iter(fresh.values())))} runs) | ms, min – max |", "|---|---:|"]
            lines += [f"| {k} | {1e3 * min(v):.0f} – {1e3 * max(v):.0f} |" for k, v in fresh.items()]
        if "table_distance_rad" in r:
            lines += [
                "",
                f"Closest seed-table entry to a target q*: {r['table_distance_rad']:.3f} rad (max over joints).",
            ]
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200, help="random targets per arm (default 200; 1000 for the table)")
    parser.add_argument("--arm", choices=("k1207", "panda", "both"), default="both")
    parser.add_argument("--zero-offset", action="store_true", help="the zero-offset K-1207")
    parser.add_argument("--seed", type=int, default=1207, help="random seed")
    parser.add_argument("--no-baselines", action="store_true", help="ours only")
    parser.add_argument(
        "--check-between", action="store_true", help="check each solve right after it (cold caches for the next)"
    )
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--markdown", metavar="JSON", help="print the tables of a --json result file as Markdown")
    args = parser.parse_args()
    global CHECK_BETWEEN
    CHECK_BETWEEN = args.check_between
    if args.markdown:
        with open(args.markdown, encoding="utf-8") as fh:
            print(markdown(json.load(fh)))
        return
    names = ("k1207", "panda") if args.arm == "both" else (args.arm,)
    res: dict[str, Any] = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}",
        "arms": {},
    }
    for name in names:
        bench = Bench(name, args.zero_offset)
        first = first_calls(Bench(name, args.zero_offset))
        fresh = fresh_process_first_calls(bench)
        res["arms"][name] = run_arm(bench, args.n, args.seed, not args.no_baselines) | {
            "first_call_s": first,
            "fresh_process_s": fresh,
            "table_distance_rad": table_distance(bench, bench.targets(args.n, args.seed)[0]),
        }
    if args.json:
        print(json.dumps(res, indent=2))
        return
    print(f"{res['machine']}; success = every recomputed residual <= {TOL:g} inside the limits; medians (noisy)")
    for r in res["arms"].values():
        print(f"\n{r['arm']}: {r['targets']} targets")
        for mode, rows in r["modes"].items():
            ref = rows["ours (pose + psi)"]["median_us"]
            cref = rows["ours (pose + psi)"]["cpu_median_us"]
            fell = rows["ours (pose + psi)"]["python_fallbacks"]
            print(f"  {mode}: ours finished by the Python solver on {fell} targets")
            print(
                f"  {mode:9} {'solver':34} {'t/ours':>7} {'cpu/ours':>8} {'success':>8} {'worst':>9} "
                f"{'median':>10} {'p99':>10} {'cpu med.':>10} {'cpu p99':>10}"
            )
            for solver, m in rows.items():
                print(
                    f"  {'':9} {solver:34} {m['median_us'] / ref:7.2f} {m['cpu_median_us'] / cref:8.2f} "
                    f"{100 * m['success_rate']:7.2f}% {m['worst_residual']:9.1e} {m['median_us']:8.1f}us "
                    f"{m['p99_us']:8.1f}us {m['cpu_median_us']:8.1f}us {m['cpu_p99_us']:8.1f}us"
                )
        print("  impossible targets (median of 3):")
        for case, m in r["failure"].items():
            shown = m if isinstance(m, str) else f"{m['median_ms']:9.2f} ms  solved={m['solved']}"
            print(f"    {case:70} {shown[:140]}")
        print("  batch (all targets, seconds):")
        for k, v in r["batch"].items():
            print(f"    {k:40} {v:9.3f}")
        print("  first call on a new arm:")
        for k, v in r["first_call_s"].items():
            print(f"    {k:40} {1e3 * v:9.1f} ms")
        print("  in a new process (min - max over runs):")
        for k, v in r["fresh_process_s"].items():
            print(f"    {k:40} {1e3 * min(v):9.1f} - {1e3 * max(v):.1f} ms")
        print(f"  closest seed-table entry to a target: {r['table_distance_rad']:.3f} rad")


if __name__ == "__main__":
    main()
