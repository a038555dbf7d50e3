"""IK benchmark: random reachable targets (random q → (0T7, ψ)), solved back with k1207.ik.

    python benchmarks/ik.py [--n 1000] [--zero-offset] [--seed 1207] [--json]

Three modes per target: the seed q + N(0, 0.4 rad) alone (``restarts=False``), the same seed with
the default fallback to the deterministic seeds, and no seed. Reports success rate, worst residual
(as reported, and recomputed independently from the reference D-H iteration), median and p99 time.
Then the time to fail on targets with no solution (:func:`failure_cases`), median of 5 runs each.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
import pinocchio as pin

from k1207 import K1207, SEWArm
from k1207.dh import link_transforms
from k1207.robot import LINK_FRAMES
from k1207.urdf import urdf_text

SAMPLE_Q = np.array([0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2])


def _independent_error(q: np.ndarray, T: np.ndarray, psi: float, zero_offset: bool) -> float:
    """max(position m, orientation rad, ψ rad) error of q from the reference iteration (not Pinocchio)."""
    F = link_transforms(q, zero_offset)
    S, E, W = F[1, :3, 3], F[4, :3, 3], F[7, :3, 3]
    w_hat = (W - S) / np.linalg.norm(W - S)
    p = (E - S) - w_hat * (w_hat @ (E - S))
    psi_q = np.arctan2(w_hat @ np.cross((0, 0, 1), p), p[2])
    pos = np.linalg.norm(F[7, :3, 3] - T[:3, 3])
    ori = 2 * np.arcsin(min(1.0, np.linalg.norm(F[7, :3, :3] - T[:3, :3]) / (2 * np.sqrt(2))))
    return float(max(pos, ori, abs(np.angle(np.exp(1j * (psi_q - psi))))))


def run(n: int, zero_offset: bool, seed: int) -> dict:
    arm = K1207(zero_offset=zero_offset)
    rng = np.random.default_rng(seed)
    q_true = rng.uniform(-np.pi, np.pi, (n, 7))
    noise = rng.normal(0.0, 0.4, (n, 7))
    st = arm.state(q_true)
    Ts, psis = st.end_effector, st.elbow.psi
    keep = np.isfinite(psis)
    modes = {
        "perturbed seed, no restarts": lambda i: {"q0": q_true[i] + noise[i], "restarts": False},
        "perturbed seed (default: restarts on failure)": lambda i: {"q0": q_true[i] + noise[i]},
        "no seed": lambda i: {},
    }
    out: dict = {"arm": repr(arm), "targets": int(keep.sum()), "psi_undefined_skipped": int((~keep).sum()), "modes": {}}
    for name, kwargs in modes.items():
        times, ok, worst, worst_ind, iters = [], 0, 0.0, 0.0, []
        for i in np.flatnonzero(keep):
            t0 = time.perf_counter()
            r = arm.ik(Ts[i], psis[i], **kwargs(i))
            times.append(time.perf_counter() - t0)
            iters.append(r.iterations)
            if r.success:
                ok += 1
                worst = max(worst, r.max_residual)
                worst_ind = max(worst_ind, _independent_error(r.q, Ts[i], psis[i], zero_offset))
        t = np.array(times) * 1e3
        out["modes"][name] = {
            "success_rate": ok / len(times),
            "failures": len(times) - ok,
            "worst_residual_reported": worst,
            "worst_error_independent": worst_ind,
            "median_ms": float(np.median(t)),
            "p99_ms": float(np.percentile(t, 99)),
            "median_iterations": float(np.median(iters)),
        }
    out["failure_cases"] = failure_cases(zero_offset)
    out["machine"] = f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"
    return out


def failure_cases(zero_offset: bool) -> dict:
    """Seconds (median of 5) and reason of ``arm.ik`` on targets without a solution, no seed given.

    Positions along a fixed direction from O_1 at 1.35 m (beyond the reach interval of either arm)
    and 1 mm below the interval's upper end (inside the certified bound but beyond the largest
    distance found by gradient ascent; the offset arm only, the zero-offset bound d3 + d5 is exact); the
    farthest position with its orientation turned by 1.5 rad about y_7 (offset arm); and a ψ that the pose's
    self-motion cannot reach on the K-1207 with joint limits q* ± 0.3 rad.
    """
    from k1207.ik import reach_interval

    arm = K1207(zero_offset=zero_offset)
    _, _, r_max = reach_interval(arm)
    u = np.array([0.6, 0.0, 0.8])
    stretched = SAMPLE_Q.copy()  # gradient ascent on ‖W − O_1‖: the farthest reach, up to rounding
    for _ in range(300):
        f = [
            np.linalg.norm(arm.fk(stretched + h)[:3, 3]) - np.linalg.norm(arm.fk(stretched - h)[:3, 3])
            for h in np.eye(7) * 1e-6
        ]
        stretched = stretched + 0.5 * np.array(f) / 2e-6
    model = pin.buildModelFromXML(urdf_text(zero_offset))
    model.lowerPositionLimit, model.upperPositionLimit = SAMPLE_Q - 0.3, SAMPLE_Q + 0.3
    limited = SEWArm(
        model, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7", link_frames=LINK_FRAMES
    )
    cases = {}
    farthest = float(np.linalg.norm(arm.fk(stretched)[:3, 3]))
    distances = {"position 1.35 m from O_1": 1.35}
    if r_max - 1e-3 > farthest + 1e-4:  # the offset arm: certified bound 3 mm above the farthest reach found
        distances["position 1 mm inside the reach interval"] = r_max - 1e-3
    for name, d in distances.items():
        T = arm.fk(SAMPLE_Q)
        T[:3, 3] = d * u
        cases[name] = (arm, T, 0.3)
    if not zero_offset:  # (the zero-offset arm's spherical wrist reaches every orientation there)
        T = arm.fk(stretched)
        T[:3, :3] = T[:3, :3] @ pin.exp3(np.array([0.0, 1.5, 0.0]))
        cases["farthest position, orientation turned 1.5 rad"] = (arm, T, 0.3)
    cases["psi + pi with joint limits q* ± 0.3 rad"] = (
        limited,
        limited.fk(SAMPLE_Q),
        limited.elbow_angle(SAMPLE_Q) + np.pi,
    )
    out = {}
    for name, (a, T, psi) in cases.items():
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            r = a.ik(T, psi)
            times.append(time.perf_counter() - t0)
        out[name] = {
            "success": r.success,
            "median_ms": 1e3 * float(np.median(times)),
            "seeds_tried": r.seeds_tried,
            "reason": r.reason,
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="number of random targets (default 1000)")
    parser.add_argument("--zero-offset", action="store_true", help="the zero-offset arm")
    parser.add_argument("--seed", type=int, default=1207, help="random seed")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    res = run(args.n, args.zero_offset, args.seed)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    print(f"{res['arm']}: {res['targets']} targets (tol 1e-12 per residual), {res['machine']}")
    print(f"{'mode':48} {'success':>9} {'worst res.':>11} {'indep.':>9} {'median':>9} {'p99':>9} {'iters':>6}")
    for name, m in res["modes"].items():
        print(
            f"{name:48} {100 * m['success_rate']:8.2f}% {m['worst_residual_reported']:11.1e} "
            f"{m['worst_error_independent']:9.1e} {m['median_ms']:7.2f}ms {m['p99_ms']:7.1f}ms "
            f"{m['median_iterations']:6.0f}"
        )
    print("no solution (no seed), median of 5 runs:")
    for name, m in res["failure_cases"].items():
        print(
            f"  {name:48} {m['median_ms']:8.1f}ms {m['seeds_tried']:3d} seeds  success={m['success']}  "
            f"{m['reason'][:55]}…"
        )


if __name__ == "__main__":
    main()
