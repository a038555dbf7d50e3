"""IK benchmark: random reachable targets (random q → (0T7, ψ)), solved back with k1207.ik.

    python benchmarks/ik.py [--n 1000] [--zero-offset] [--seed 1207] [--json]

Three modes per target: the seed q + N(0, 0.4 rad) alone (``restarts=False``), the same seed with
the default fallback to the deterministic seeds, and no seed. Reports success rate, worst residual
(as reported, and recomputed independently from the reference D-H iteration), median and p99 time.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from k1207 import K1207
from k1207.dh import link_transforms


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
    out["machine"] = f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"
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


if __name__ == "__main__":
    main()
