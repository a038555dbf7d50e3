"""Every solution of a pose on the command line: ``k1207 ik --all``, ``k1207 psi-range`` and the
every-loop plot of ``k1207 self-motion --plot``.

Registered by :func:`k1207.cli.build_parser` through :func:`add_psi_range_command`; ``cli`` calls
:func:`print_ik_all` and :func:`plot_loops`. Imports from :mod:`k1207.cli` happen inside the
functions (``cli`` imports this module).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .arm import SEWArm
    from .ik import SelfMotionSweep
    from .solutions import SelfMotionLoop

__all__ = ["add_psi_range_command", "loop_of", "plot_loops", "pose_residuals", "print_ik_all"]

Array = NDArray[np.float64]

IK_ALL_MAX_TOL = 1e-3  # ik_all's own bound on tol (m, rad): its roots are Newton-polished to far less


def pose_residuals(arm: SEWArm, q: Array, T: Array, psi: float) -> tuple[float, float, float]:
    """(position m, orientation rad, |Δψ| rad) of q against the pose T and elbow angle ψ.

    The orientation residual is the angle of T_Rᵀ R(q), atan2(|vee|/2, (tr − 1)/2): accurate at
    every angle (arccos alone loses digits near 0).
    """
    from .angles import wrap_angle

    Tq = arm.fk(q)
    R = T[:3, :3].T @ Tq[:3, :3]
    vee = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    orientation = math.atan2(0.5 * float(np.linalg.norm(vee)), 0.5 * (float(np.trace(R)) - 1.0))
    position = float(np.linalg.norm(Tq[:3, 3] - T[:3, 3]))
    return position, orientation, abs(float(wrap_angle(arm.elbow_angle(q) - psi)))


def print_ik_all(args: argparse.Namespace, arm: SEWArm, T: Array, psi: float) -> int:
    """``k1207 ik --all``: every configuration of (T, ψ) inside the joint limits; exit 1 when none."""
    from .cli import CLIError, _dumps

    if args.q0 is not None:
        raise CLIError("--q0 is an initial guess for one solution; --all finds every configuration without one")
    if args.tol >= IK_ALL_MAX_TOL:
        raise CLIError(f"--tol with --all must be below {IK_ALL_MAX_TOL:g} (m, rad), got {args.tol:g}")
    Q = arm.ik_all(T, psi, tol=args.tol)
    res = np.array([pose_residuals(arm, q, T, psi) for q in Q]).reshape(-1, 3)
    if args.json:
        print(
            _dumps(
                {
                    "arm": repr(arm),
                    "psi": psi,
                    "tol": args.tol,
                    "count": len(Q),
                    "q": Q,
                    "residual": res.max(axis=1) if len(Q) else [],
                    "position_residual": res[:, 0],
                    "orientation_residual": res[:, 1],
                    "psi_residual": res[:, 2],
                }
            )
        )
        return 0 if len(Q) else 1
    print(f"{arm!r}: every configuration for psi = {psi:+.9f} rad ({np.rad2deg(psi):+.4f}°)")
    if not len(Q):
        print("no configuration inside the joint limits: 0 solutions (the pose is out of reach, or every")
        print("configuration with this psi violates a joint limit; k1207 psi-range gives the feasible psi)")
        return 1
    print(
        f"{len(Q)} configuration{'s' if len(Q) != 1 else ''} inside the joint limits; q1 … q7 in rad; "
        f"residual = max(position m, orientation rad, |Δψ| rad), each ≤ tol {args.tol:g}"
    )
    print(f"{'#':>3}  " + " ".join(f"{'q' + str(j + 1):>13}" for j in range(7)) + f"  {'residual':>9}")
    for k, (q, r) in enumerate(zip(Q, res.max(axis=1), strict=True), 1):
        print(f"{k:>3}  " + " ".join(f"{v:+13.9f}" for v in q) + f"  {r:9.2e}")
    if args.deg:
        print("q1 … q7 in deg")
        for k, q in enumerate(Q, 1):
            print(f"{k:>3}  " + " ".join(f"{v:+13.6f}" for v in np.rad2deg(q)))
    return 0


# -- k1207 psi-range ---------------------------------------------------------------------------------


def add_psi_range_command(sub: Any) -> argparse.ArgumentParser:
    """Add ``psi-range`` to the subparsers of ``k1207``."""
    from .cli import add_arm_arguments, pose_arguments, subcommand

    p = subcommand(
        sub,
        "psi-range",
        "the elbow angles psi reachable at a pose inside the joint limits",
        "The pose is --T (16 numbers), --xyz with --rpy or --quat, or that of --q (default: the configuration "
        "fk uses). Prints the sorted, merged intervals [lo, hi] of psi on [-pi, pi] (an interval across ±pi "
        "is split in two; ends exact to 1e-9 rad) and the fraction of the circle they cover. Exit status 1 "
        "when no psi is feasible.",
    )
    pose_arguments(p, "pose (one form, or --q)")
    p.add_argument("--q", metavar="q1,…,q7", help="take the pose 0T7(q) of this configuration (rad unless --deg)")
    p.add_argument("--deg", action="store_true", help="--q and --rpy in degrees")
    p.add_argument("--json", action="store_true", help='JSON: {"intervals": [[lo, hi], …], "fraction": …} (rad)')
    add_arm_arguments(p)
    p.set_defaults(func=_cmd_psi_range)
    return p


def _cmd_psi_range(args: argparse.Namespace) -> int:
    from .cli import CLIError, _dumps, _q_of, arm_from_args, parse_pose

    pose_given = [o for o, v in (("--T", args.T), ("--xyz", args.xyz), ("--rpy", args.rpy), ("--quat", args.quat)) if v]
    if pose_given and args.q is not None:
        raise CLIError(f"give the pose either as {' and '.join(pose_given)} or as --q, not both")
    T = parse_pose(args) if pose_given else None
    arm = arm_from_args(args)
    if T is None:
        q = _q_of(args, arm)
        T = arm.fk(q)
        source = "0T7(q), q = (" + ", ".join(f"{v:+.6f}" for v in q) + ") rad"
    else:
        source = "the given pose"
    intervals = arm.psi_intervals(T)
    fraction = sum(hi - lo for lo, hi in intervals) / (2 * math.pi)
    if args.json:
        print(_dumps({"arm": repr(arm), "intervals": [list(iv) for iv in intervals], "fraction": fraction}))
        return 0 if intervals else 1
    print(f"{arm!r}: feasible psi at {source}, inside the joint limits")
    if not intervals:
        print("no feasible psi: the pose is out of reach, or every configuration of it violates a joint limit")
        return 1
    print(f"{len(intervals)} interval{'s' if len(intervals) != 1 else ''}, {100 * fraction:.2f}% of the circle")
    print(f"{'lo [rad]':>13} {'hi [rad]':>13}  {'lo [deg]':>11} {'hi [deg]':>11}")
    for lo, hi in intervals:
        print(f"{lo:+13.9f} {hi:+13.9f}  {math.degrees(lo):+11.5f} {math.degrees(hi):+11.5f}")
    if len(intervals) > 1 and intervals[0][0] == -math.pi and intervals[-1][1] == math.pi:
        print("(the first and the last interval join across ±pi)")
    return 0


# -- k1207 self-motion --plot ------------------------------------------------------------------------


def loop_of(loops: list[SelfMotionLoop], q: Array) -> tuple[int, float]:
    """(index, distance): the loop with the row nearest to q, joint angles compared modulo 2π (rad)."""
    from .angles import wrap_angles

    best, distance = -1, math.inf
    for i, loop in enumerate(loops):
        d = float(np.min(np.linalg.norm(wrap_angles(loop.q - q), axis=1)))
        if d < distance:
            best, distance = i, d
    return best, distance


def plot_loops(args: argparse.Namespace, arm: SEWArm, q: Array, sweep: SelfMotionSweep, path: Path, title: str) -> str:
    """Draw every self-motion loop of 0T_ee(q) (the start loop highlighted, feasible ψ shaded).

    Returns the line the command prints. An arm the every-loop search does not take gets the plot of
    the sweep from q instead, with a note.
    """
    from .cli import _warn
    from .exceptions import ModelNotSupported
    from .ik import singularities
    from .plot import plot_self_motion, plot_self_motion_loops

    T = arm.fk(q)
    try:
        loops = arm.self_motion_loops(T)
        intervals = arm.psi_intervals(T)
    except ModelNotSupported as exc:
        _warn(args, "note", f"{exc}: plotting the sweep from --q instead of every loop")
        plot_self_motion(sweep, path, title=title)
        return f"plot written to {path} (the sweep from --q)"
    start, distance = loop_of(loops, q)
    step = float(np.max(np.linalg.norm(np.diff(loops[start].q, axis=0), axis=1))) if loops else 0.0
    if not loops or distance > step:  # q lies within one row spacing of its own loop
        _warn(args, "warning", f"--q is {distance:.2g} rad from the nearest traced loop: no start loop highlighted")
        start = -1
    sigma = [np.array([singularities(arm, row).sigma_min_augmented for row in loop.q]) for loop in loops]
    plot_self_motion_loops(
        loops,
        path,
        start_q=q,
        start_psi=sweep.psi_start,
        start_loop=start if start >= 0 else None,
        intervals=intervals,
        sigma_min=sigma,
        title=title,
    )
    folds = sum(len(loop.folds) for loop in loops)
    where = f"start on loop {start + 1}" if start >= 0 else "start loop not found"
    return f"plot written to {path}: {len(loops)} loops, {folds} folds, {where}"
