"""Map of the K-1207 with joint limits over a vertical plane: the feasible-ψ fraction and the
number of solutions at ψ = 0, hand pointing straight down.

    python viz/psi_map.py           # writes viz/psi_map.png (25 × 25 poses, under 2 min on 2 cores)

The joint limits are set in the generated URDF (joints 1, 2, 4, 6; the others turn fully), as a
user would for a real arm. Each grid point is the wrist (= end-effector) position in the x–z plane
of the base; white cells are out of reach, grey cells are poses whose loops could not be traced
whole (singular poses).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from k1207 import SEWArm
from k1207.solutions import count_map, feasible_fraction_map
from k1207.urdf import write_urdf

HERE = Path(__file__).resolve().parent
LIMITS = {"joint_1": (-2.0, 2.0), "joint_2": (-1.5, 1.5), "joint_4": (-2.2, 0.0), "joint_6": (-1.2, 1.2)}  # rad
N = 25  # grid points per axis
DOWN = np.diag([1.0, -1.0, -1.0])  # end-effector z axis along −z of the base


def limited_k1207(directory: Path) -> SEWArm:
    """The K-1207 loaded from its URDF generated with LIMITS."""
    path = write_urdf(directory / "k1207_limited.urdf", limits=LIMITS)
    return SEWArm.from_urdf(path, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7")


def main(out: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        arm = limited_k1207(Path(tmp))
    # the plane's extent: the reach of the wrist over random configurations, plus a margin
    rng = np.random.default_rng(0)
    P = np.array([arm.fk(q)[:3, 3] for q in rng.uniform(-np.pi, np.pi, (2000, 7))])
    r = 1.05 * float(np.max(np.linalg.norm(P[:, :2], axis=1)))
    zlo, zhi = 1.05 * float(P[:, 2].min()), 1.05 * float(P[:, 2].max())
    xs, zs = np.linspace(-r, r, N), np.linspace(zlo, zhi, N)
    Ts = np.tile(np.eye(4), (N * N, 1, 1))
    Ts[:, :3, :3] = DOWN
    X, Z = np.meshgrid(xs, zs)
    Ts[:, 0, 3], Ts[:, 2, 3] = X.ravel(), Z.ravel()
    arm.psi_intervals(Ts[0])  # load the compiled kernels before timing
    t0 = time.perf_counter()
    frac = feasible_fraction_map(arm, Ts, incomplete=True).reshape(N, N)
    count = count_map(arm, Ts, 0.0, incomplete=True).reshape(N, N)
    print(f"{2 * N * N} pose maps in {time.perf_counter() - t0:.1f} s", file=sys.stderr)

    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.4), dpi=90, constrained_layout=True)
    extent = (xs[0] - 0.5 * (xs[1] - xs[0]), xs[-1] + 0.5 * (xs[1] - xs[0]),
              zs[0] - 0.5 * (zs[1] - zs[0]), zs[-1] + 0.5 * (zs[1] - zs[0]))  # fmt: skip
    failed = np.ma.masked_where(~np.isnan(frac), np.ones_like(frac))  # grey: loops not traced whole
    panels = [
        (np.ma.masked_where(~(frac > 0), frac), plt.get_cmap("viridis"), (0.0, 1.0), "feasible ψ / 2π",
         "feasible fraction of ψ (white: none)"),
        (np.ma.masked_where(count <= 0, count.astype(float)), plt.get_cmap("viridis", max(1, int(count.max()))),
         (0.5, max(1, int(count.max())) + 0.5), "solutions", "number of solutions at ψ = 0 (white: none)"),
    ]  # fmt: skip
    for ax, (data, cmap, (lo, hi), label, title) in zip(axes, panels, strict=True):
        im = ax.imshow(data, origin="lower", extent=extent, cmap=cmap, vmin=lo, vmax=hi, interpolation="nearest")
        ax.imshow(failed, origin="lower", extent=extent, cmap="Greys", vmin=0.0, vmax=2.0, interpolation="nearest")
        ticks = None if label != "solutions" else range(1, int(hi) + 1)
        fig.colorbar(im, ax=ax, label=label, ticks=ticks, shrink=0.9)
        ax.set_title(title, fontsize=10)
    for ax in axes:
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_aspect("equal")
        ax.plot(0.0, 0.0, "k+", ms=8)  # the base
    fig.suptitle("K-1207 with joint limits, hand pointing down, wrist in the x–z plane", fontsize=11)
    fig.savefig(out)
    print(out)


if __name__ == "__main__":
    main(HERE / "psi_map.png")
