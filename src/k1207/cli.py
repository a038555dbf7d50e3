"""Command-line interface: ``k1207 urdf``, ``k1207 fk``, … (see ``k1207 --help``)."""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import logging
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .arm import SEWArm
from .urdf import joint_range, urdf_text

__all__ = [
    "EXTRAS",
    "PANDA_READY_Q",
    "SAMPLE_Q",
    "CLIError",
    "add_arm_arguments",
    "arm_from_args",
    "build_parser",
    "default_q",
    "main",
    "parse_numbers",
    "parse_pose",
    "parse_q",
    "pose_arguments",
    "register_subcommand",
    "subcommand",
]

SAMPLE_Q = (0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2)  # rad: a generic K-1207 configuration, ψ well defined
# rad: the Panda's "ready" pose of Franka's examples (inside its joint limits, ψ defined)
PANDA_READY_Q = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)

# optional dependencies: extra -> modules it provides (checked before a command does any work)
EXTRAS = {
    "viewer": ("meshcat", "PIL"),
    "validate": ("yourdfpy", "mujoco", "roboticstoolbox"),
    "plot": ("matplotlib",),
    "panda": ("dist:example-robot-data",),  # a data package: no module, found by its distribution
}
ROTATION_PROJECT_TOL = 1e-5  # max|RᵀR − I| a --T rotation may have and still be projected onto SO(3)
MAX_FRAMES = 10_000  # animation frames (each is a full scene update in the page)


class CLIError(ValueError):
    """A command-line argument is wrong: reported with the subcommand's usage, exit status 2."""


def _warn(args: argparse.Namespace | None, kind: str, message: str) -> None:
    """One line on stderr: ``k1207 <command>: <kind>: message``."""
    prog = getattr(args, "_prog", "k1207")
    print(f"{prog}: {kind}: {message}", file=sys.stderr)


def parse_numbers(text: str, count: int, option: str) -> np.ndarray:
    """Parse ``count`` comma-separated finite numbers for ``option`` (CLIError naming it otherwise)."""
    fields = text.replace(" ", "").split(",")
    if text.strip() == "":
        raise CLIError(f"{option} expects {count} comma-separated numbers, got nothing")
    if len(fields) != count:
        raise CLIError(f"{option} expects {count} comma-separated numbers, got {len(fields)} in {text!r}")
    values = []
    for k, field in enumerate(fields, 1):
        if field == "":
            raise CLIError(f"{option} expects {count} comma-separated numbers; field {k} of {text!r} is empty")
        try:
            value = float(field)
        except ValueError:
            raise CLIError(f"{option} expects {count} comma-separated numbers; field {k} is {field!r}") from None
        if not math.isfinite(value):
            raise CLIError(f"{option} expects finite numbers; field {k} is {field!r}")
        values.append(value)
    return np.array(values)


def _angles(values: np.ndarray, degrees: bool, option: str, args: argparse.Namespace | None = None) -> np.ndarray:
    """Radians from an angle option; warns when radians look like degrees (beyond 2π, no --deg)."""
    if degrees:
        return np.deg2rad(values)
    big = float(np.max(np.abs(values))) if values.size else 0.0
    if big > 2 * math.pi:
        _warn(args, "warning", f"{option} has an angle of {big:g} rad (beyond 2π): if these are degrees, add --deg")
    return values


def parse_q(
    text: str, degrees: bool = False, option: str = "--q", args: argparse.Namespace | None = None
) -> np.ndarray:
    """Parse ``q1,…,q7`` into radians, with a message naming ``option`` and the expected form on failure."""
    return _angles(parse_numbers(text, 7, option), degrees, option, args)


def default_q(arm: SEWArm) -> np.ndarray:
    """The configuration used when --q is not given: inside the arm's joint limits.

    The K-1207: :data:`SAMPLE_Q`; the Panda: :data:`PANDA_READY_Q`; any other arm: the middle of
    its joint limits (0 for a joint without finite limits).
    """
    from .robot import K1207

    if isinstance(arm, K1207):
        return np.array(SAMPLE_Q)
    if arm.model.name == "panda" or "panda" in str(getattr(arm, "shoulder", "")):
        return np.array(PANDA_READY_Q)
    lo = np.asarray(arm.model.lowerPositionLimit, dtype=np.float64)
    hi = np.asarray(arm.model.upperPositionLimit, dtype=np.float64)
    finite = np.isfinite(lo) & np.isfinite(hi) & (hi - lo < 1e10)
    return np.where(finite, (lo + hi) / 2, 0.0)


def _q_of(args: argparse.Namespace, arm: SEWArm) -> np.ndarray:
    """--q in radians, or the arm's :func:`default_q`."""
    return default_q(arm) if args.q is None else parse_q(args.q, args.deg, "--q", args)


def _wrap_psi(psi: float, args: argparse.Namespace) -> float:
    """ψ in radians wrapped to (−π, π], with a note when it was outside [−π, π]."""
    if -math.pi <= psi <= math.pi:
        return psi
    from .angles import reduce_angle

    wrapped = reduce_angle(psi)
    _warn(args, "note", f"ψ = {psi:g} rad is outside [−π, π]: wrapped to {wrapped:+.9f} rad")
    return wrapped


def _project_rotation(T: np.ndarray, args: argparse.Namespace) -> np.ndarray:
    """T with its rotation projected onto SO(3) when within :data:`ROTATION_PROJECT_TOL` (note), else CLIError."""
    R = T[:3, :3]
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if not np.allclose(T[3], (0, 0, 0, 1), rtol=0, atol=ROTATION_PROJECT_TOL):
        raise ValueError(f"--T: the bottom row (0, 0, 0, 1) of a pose is {', '.join(f'{v:g}' for v in T[3])}")
    if err > ROTATION_PROJECT_TOL or np.linalg.det(R) <= 0:
        raise ValueError(
            f"--T: the rotation part is not a rotation (max|RᵀR − I| = {err:.2e}, det R = {np.linalg.det(R):.6f}); "
            f"expected a rotation to {ROTATION_PROJECT_TOL:g}"
        )
    out = T.copy()
    out[3] = (0, 0, 0, 1)
    if err > 1e-12:
        U, _, Vt = np.linalg.svd(R)
        out[:3, :3] = U @ Vt  # the nearest rotation in the Frobenius norm (det > 0 here)
        _warn(args, "note", f"--T rotation is {err:.1e} from orthonormal (max|RᵀR − I|): projected onto SO(3)")
    return out


def parse_pose(args: argparse.Namespace) -> np.ndarray:
    """The 4×4 pose of ``--T``, ``--xyz`` with ``--rpy``, or ``--xyz`` with ``--quat`` (exactly one form)."""
    from .report import matrix_from_quaternion, matrix_from_rpy

    given = [o for o, v in (("--T", args.T), ("--xyz", args.xyz), ("--rpy", args.rpy), ("--quat", args.quat)) if v]
    if args.T is not None:
        if len(given) > 1:
            raise CLIError(f"give the pose either as --T or as --xyz with --rpy or --quat, not {' and '.join(given)}")
        return _project_rotation(parse_numbers(args.T, 16, "--T").reshape(4, 4), args)
    if args.xyz is None or (args.rpy is None) == (args.quat is None):
        raise CLIError(
            "the pose is needed: --T r11,…,1 (16 numbers), or --xyz X,Y,Z with one of --rpy R,P,Y or --quat W,X,Y,Z"
            + (f" (got {' and '.join(given)})" if given else "")
        )
    T = np.eye(4)
    T[:3, 3] = parse_numbers(args.xyz, 3, "--xyz")
    if args.rpy is not None:
        T[:3, :3] = matrix_from_rpy(_angles(parse_numbers(args.rpy, 3, "--rpy"), args.deg, "--rpy", args))
    else:
        quat = parse_numbers(args.quat, 4, "--quat")
        norm = float(np.linalg.norm(quat))
        if abs(norm - 1) > ROTATION_PROJECT_TOL:
            raise CLIError(f"--quat expects a unit quaternion W,X,Y,Z; |q| = {norm:.6g}")
        T[:3, :3] = matrix_from_quaternion(quat / norm)
    return T


def pose_arguments(p: argparse.ArgumentParser, title: str = "pose (one form)") -> None:
    """The pose options :func:`parse_pose` reads: --T, or --xyz with --rpy or --quat."""
    pose = p.add_argument_group(title)
    pose.add_argument(
        "--T",
        metavar="r11,…,1",
        help="0T7 as 16 comma-separated numbers, row-major 4x4, metres (fk's 6-decimal print is accepted: a "
        f"rotation within {ROTATION_PROJECT_TOL:g} of orthonormal is projected onto SO(3), with a note)",
    )
    pose.add_argument("--xyz", metavar="X,Y,Z", help="position of the end effector in F_0 (m)")
    pose.add_argument(
        "--rpy", metavar="R,P,Y", help="orientation as URDF roll, pitch, yaw: Rz(Y)·Ry(P)·Rx(R) (rad unless --deg)"
    )
    pose.add_argument("--quat", metavar="W,X,Y,Z", help="orientation as a unit quaternion")


# -- numeric option types: argparse names the option in their errors ------------------------------


def _int_in(lo: int, hi: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer {lo} … {hi}, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected an integer {lo} … {hi}, got {value}")
        return value

    parse.__name__ = "integer"
    return parse


def _float_in(lo: float, hi: float, low_open: bool = False) -> Callable[[str], float]:
    bracket = "(" if low_open else "["

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number in {bracket}{lo:g}, {hi:g}], got {text!r}") from None
        if not (math.isfinite(value) and (lo < value if low_open else lo <= value) and value <= hi):
            raise argparse.ArgumentTypeError(f"expected a number in {bracket}{lo:g}, {hi:g}], got {text!r}")
        return value

    parse.__name__ = "number"
    return parse


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


# -- outputs: refuse a directory, a missing parent, an unwritable place, before the work ---------------


def _output(path: str, option: str) -> Path:
    """``path`` as a file the command may write (CLIError naming ``option`` otherwise).

    Missing parent directories are refused, not created.
    """
    out = Path(path)
    if out.is_dir():
        raise CLIError(f"{option} {path}: is a directory; give a file name")
    parent = out.parent
    if not parent.is_dir():
        raise CLIError(f"{option} {path}: directory {str(parent)!r} does not exist (create it first)")
    existed = out.exists()
    try:  # a real probe: permissions alone do not tell (root, read-only or special file systems)
        with open(out, "a", encoding="utf-8"):
            pass
    except OSError as exc:
        raise CLIError(f"{option} {path}: not writable ({exc.strerror or exc})") from None
    if not existed:
        out.unlink()
    return out


def _write_error(exc: OSError, what: str) -> str:
    return f"cannot write {what}: {exc.strerror or exc}"


def _joint_limits(specs: list[str]) -> dict[str, tuple[float, float]]:
    """--limit JOINT=LO,HI options (rad) as urdf_text's ``limits``, each checked (CLIError naming it)."""
    limits: dict[str, tuple[float, float]] = {}
    for spec in specs:
        name, sep, values = (part.strip() for part in spec.partition("="))
        parts = values.split(",")
        if not sep or len(parts) != 2:
            raise CLIError(f"--limit {spec!r}: expected JOINT=LO,HI in rad, e.g. joint_2=-1.5,1.5")
        if name in limits:
            raise CLIError(f"--limit {spec!r}: {name} is given twice")
        try:
            limits[name] = joint_range(name, parts)
        except ValueError as exc:
            raise CLIError(f"--limit {spec!r}: {exc}") from None
    return limits


def _cmd_urdf(args: argparse.Namespace) -> int:
    text = urdf_text(zero_offset=args.zero_offset, limits=_joint_limits(args.limit))
    if args.output:
        out = _output(args.output, "-o/--output")
        try:
            out.write_text(text, encoding="utf-8")
        except OSError as exc:
            raise OSError(exc.errno, _write_error(exc, str(out))) from None
    else:
        sys.stdout.write(text)
    return 0


def add_arm_arguments(p: argparse.ArgumentParser) -> None:
    """Options choosing the arm: the K-1207 (default), ``--panda``, or ``--urdf FILE`` with S, E, W frames."""
    g = p.add_argument_group("arm (default: the K-1207)")
    g.add_argument("--zero-offset", action="store_true", help="the zero-offset K-1207")
    g.add_argument("--panda", action="store_true", help="the Franka Panda from example-robot-data (extra 'panda')")
    g.add_argument("--urdf", metavar="FILE", help="any 7-DOF arm from a URDF; needs the four frame options below")
    g.add_argument("--shoulder", metavar="LINK", help="link whose origin is S (with --urdf; --panda: to override)")
    g.add_argument("--elbow", metavar="LINK", help="link whose origin is E (with --urdf; --panda: to override)")
    g.add_argument("--wrist", metavar="LINK", help="link whose origin is W (with --urdf; --panda: to override)")
    g.add_argument("--end-effector", metavar="LINK", help="end-effector link (with --urdf; --panda: to override)")
    g.add_argument("--lock", metavar="JOINT", action="append", default=[], help="joint to lock (repeatable, --urdf)")
    g.add_argument("--package-dir", metavar="DIR", action="append", default=[], help="package:// root (--urdf)")
    from .sew import CONVENTIONS

    g.add_argument("--sew", choices=tuple(CONVENTIONS), default="conventional", help="the SEW angle ψ (k1207.sew)")


def _check_urdf_file(path: str) -> None:
    """Refuse a --urdf FILE that is missing or not URDF XML, before Pinocchio's parser sees it."""
    if not Path(path).is_file():
        raise ValueError(f"--urdf {path}: no such file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"--urdf {path}: not a URDF file (XML parse error: {exc})") from None
    except OSError as exc:
        raise ValueError(f"--urdf {path}: cannot read it ({exc.strerror})") from None
    if root.tag != "robot":
        raise ValueError(f"--urdf {path}: not a URDF file (root element <{root.tag}>, expected <robot>)")


@contextlib.contextmanager
def _c_stderr_held() -> Iterator[None]:
    """Hold what C code writes to fd 2 (urdfdom's parser messages); replay it only if no exception."""
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), fd)
        ok = False
        try:
            yield
            ok = True
        finally:
            os.dup2(saved, fd)
            os.close(saved)
            if ok:
                held.seek(0)
                text = held.read().decode(errors="replace")
                if text:
                    sys.stderr.write(text)


def arm_from_args(args: argparse.Namespace) -> SEWArm:
    """The arm the options of :func:`add_arm_arguments` describe (ValueError naming what is missing)."""
    from .robot import K1207

    if args.urdf and args.panda:
        raise ValueError("give either --urdf or --panda, not both")
    frames = {k: getattr(args, k) for k in ("shoulder", "elbow", "wrist", "end_effector")}
    given = {k: v for k, v in frames.items() if v}
    chosen = "--urdf" if args.urdf else "--panda" if args.panda else None
    if chosen and args.zero_offset:
        raise ValueError(f"--zero-offset chooses the zero-offset K-1207; it does not apply to {chosen}")
    if not args.urdf:
        unused = [f"--{k.replace('_', '-')}" for k in given] if not args.panda else []
        unused += [o for o, v in (("--lock", args.lock), ("--package-dir", args.package_dir)) if v]
        if unused:
            raise ValueError(f"{', '.join(unused)} need(s) --urdf FILE (frames also work with --panda)")
    if args.panda:
        from .arms import panda

        return panda(sew=args.sew, **given)
    if args.urdf:
        missing = ["--" + k.replace("_", "-") for k, v in frames.items() if not v]
        if missing:
            raise ValueError(f"--urdf needs {', '.join(missing)} (names of links in the URDF)")
        _check_urdf_file(args.urdf)
        try:
            with _c_stderr_held():
                return SEWArm.from_urdf(
                    args.urdf, **frames, sew=args.sew, locked_joints=args.lock, package_dirs=args.package_dir
                )
        except ValueError as exc:
            message = str(exc)
            if "locked_joints" in message:  # the Python spelling; on the command line it is --lock
                message = re.sub(
                    r"lock extra joints with .*", "lock extra joints with --lock JOINT (repeatable)", message
                )
            raise ValueError(message) from None
    return K1207(zero_offset=args.zero_offset, sew=args.sew)


def _arm_flags(args: argparse.Namespace) -> str:
    """The arm options to repeat in a suggested command (K-1207 variants and the Panda)."""
    return " ".join(f for f, on in (("--panda", args.panda), ("--zero-offset", args.zero_offset)) if on)


def _dumps(data: Any) -> str:
    """Standard JSON (no NaN or Infinity: non-finite numbers become null)."""

    def clean(v: Any) -> Any:
        if isinstance(v, float):
            return v if math.isfinite(v) else None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, np.ndarray):
            return clean(v.tolist())
        if isinstance(v, np.generic):
            return clean(v.item())
        return v

    return json.dumps(clean(data), indent=2, allow_nan=False)


def _cmd_fk(args: argparse.Namespace) -> int:
    from .report import fk_report, fk_summary

    arm = arm_from_args(args)
    q = _q_of(args, arm)
    if args.json:
        print(_dumps(fk_summary(arm, q)))
    else:
        print(fk_report(q, arm=arm, arm_flags=_arm_flags(args)))
    return 0


def _cmd_ik(args: argparse.Namespace) -> int:
    T = parse_pose(args)
    if not args.deg and abs(args.psi) > 2 * math.pi:
        _warn(args, "warning", f"--psi {args.psi:g} rad is beyond 2π: if it is in degrees, add --deg")
    psi = _wrap_psi(float(np.deg2rad(args.psi)) if args.deg else args.psi, args)
    q0 = None if args.q0 is None else parse_q(args.q0, args.deg, "--q0", args)
    arm = arm_from_args(args)
    if args.all:
        from .cli_solutions import print_ik_all

        return print_ik_all(args, arm, T, psi)
    r = arm.ik(T, psi, q0=q0, tol=args.tol)
    if args.json:
        print(_dumps({"arm": repr(arm), **r.as_dict()}))
    else:
        print(f"{arm!r}: IK for psi = {r.psi:+.9f} rad ({np.rad2deg(r.psi):+.4f}°)")
        print(f"success: {r.success} ({r.reason})")
        if r.q is not None:
            print("q [rad]      " + " ".join(f"{v:+.9f}" for v in r.q))
            if args.deg:
                print("q [deg]      " + " ".join(f"{v:+.6f}" for v in np.rad2deg(r.q)))
        print(
            f"residuals: position {r.position_residual:.3e} m, orientation {r.orientation_residual:.3e} rad, "
            f"psi {r.psi_residual:.3e} rad (tol {r.tol:g}); {r.iterations} iterations, {r.seeds_tried} seed(s)"
        )
    return 0 if r.success else 1


def _cmd_self_motion(args: argparse.Namespace) -> int:
    from .ik import singularities, sweep_self_motion

    plot = _output(args.plot, "--plot") if args.plot else None
    arm = arm_from_args(args)
    q = _q_of(args, arm)
    start = singularities(arm, q)
    if start.kinematic:
        raise ValueError(
            "self-motion needs a regular start: --q is a kinematic singularity "
            f"(σ_min(J^ee) = {start.sigma_min_ee:.2e}); move the joints a little"
        )
    sweep = sweep_self_motion(arm, q, n=args.n)
    reasons = list(dict.fromkeys(sweep.stopped))  # each reason once
    reached = np.flatnonzero(np.all(np.isfinite(sweep.q), axis=1))
    if len(reached) < 2:
        raise ValueError("self-motion cannot leave --q: " + ("; ".join(reasons) or "no other ψ reached"))
    plotted = ""
    if plot is not None:
        from .cli_solutions import plot_loops

        title = f"{arm!r}\nevery self-motion loop of 0T7(q), q = ({', '.join(f'{v:.3f}' for v in q)}) rad"
        try:
            plotted = plot_loops(args, arm, q, sweep, plot, title)
        except OSError as exc:
            raise OSError(exc.errno, _write_error(exc, str(plot))) from None
    if args.json:
        print(_dumps({"arm": repr(arm), **sweep.as_dict()}))
        return 0
    unit, scale = ("deg", np.rad2deg) if args.deg else ("rad", lambda v: v)
    shown = reached[:: max(1, (len(reached) - 1) // 12)]
    if shown[-1] != reached[-1]:
        shown = np.append(shown, reached[-1])
    print(f"{arm!r}: self-motion from psi = {scale(sweep.psi_start):+.6f} {unit}")
    print(
        f"showing {len(shown)} of {len(sweep.psis)} samples of psi on [-pi, pi] ({len(reached)} reached; "
        f"all of them with --json); psi and q1 … q7 in {unit}"
    )
    print(f"{'psi':>9}  " + " ".join(f"{'q' + str(j + 1):>9}" for j in range(7)) + "  manipul.  smin(J^A)")
    for k in shown:
        row = " ".join(f"{v:+9.4f}" for v in scale(sweep.q[k]))
        measures = f"{sweep.manipulability[k]:8.5f}  {sweep.sigma_min_augmented[k]:9.5f}"
        print(f"{scale(sweep.psis[k]):+9.4f}  {row}  {measures}")
    for message in reasons:
        print(message)
    if plotted:
        print(plotted)
    return 0


def _joint_sweep(q: np.ndarray, joint: int, amplitude: float, frames: int) -> np.ndarray:
    """q with joint ``joint`` (1 … 7) swept by ±amplitude rad over one period of ``frames`` frames."""
    if not 1 <= joint <= 7:
        raise ValueError(f"--animate-joint expects a joint number 1 … 7, got {joint}")
    if frames < 2:
        raise ValueError(f"--frames expects at least 2 frames, got {frames}")
    qs = np.tile(q, (frames, 1))
    qs[:, joint - 1] += amplitude * np.sin(np.linspace(0.0, 2 * np.pi, frames))
    return qs


def _view_scene(args: argparse.Namespace, viewer: object, grid: bool = True) -> object:
    """The scene of ``k1207 view``/``screenshot`` at --q (and its animation), camera fitted."""
    from .viewer import SEWScene

    if getattr(args, "animate_joint", None) is not None and getattr(args, "self_motion", False):
        raise CLIError("--animate-joint and --self-motion are two different animations: choose one")
    arm = arm_from_args(args)
    q = _q_of(args, arm)
    scene = SEWScene(arm, viewer=viewer, grid=grid)
    pose = scene.show(q)
    scene.fit_camera()
    print(f"q = [{', '.join(f'{v:+.6f}' for v in q)}] rad")
    print(pose.caption)
    if getattr(args, "animate_joint", None) is not None:
        qs = _joint_sweep(q, args.animate_joint, args.sweep, args.frames)
        scene.animate(qs, fps=args.fps, repetitions=args.repetitions)
        print(f"animation: joint {args.animate_joint} ±{args.sweep} rad, {args.frames} frames at {args.fps} fps")
    if getattr(args, "self_motion", False):
        qs, stopped = _elbow_swing(scene.arm, q, args.sweep, args.frames)
        scene.animate(qs, fps=args.fps, repetitions=args.repetitions)
        print(f"animation: self-motion, ψ swung ±{args.sweep} rad at fixed 0T_ee, {len(qs)} frames at {args.fps} fps")
        if stopped:
            print(stopped)
    return scene


def _elbow_swing(arm: object, q: np.ndarray, amplitude: float, frames: int) -> tuple[np.ndarray, str]:
    """Configurations on the self-motion manifold of 0T_ee(q) with ψ = ψ(q) + amplitude·sin(t).

    Stops at the first discontinuity the continuation reports (a fold of ψ, a joint limit) and
    returns the frames before it together with the reason.
    """
    from .exceptions import SelfMotionDiscontinuity

    if frames < 2:
        raise ValueError(f"--frames expects at least 2 frames, got {frames}")
    psi0 = arm.elbow_angle(q)  # type: ignore[attr-defined]
    psis = psi0 + amplitude * np.sin(np.linspace(0.0, 2 * np.pi, frames))
    psis = np.angle(np.exp(1j * psis))  # wrapped to (−π, π]; continuation takes the short way round
    try:
        return arm.self_motion(q, psis), ""  # type: ignore[attr-defined]
    except SelfMotionDiscontinuity as exc:
        if len(exc.rows) < 2:
            raise
        return np.asarray(exc.rows), f"self-motion stopped after {len(exc.rows)} frames: {exc}"


def _cmd_view(args: argparse.Namespace) -> int:
    from .viewer import RecordingWindow

    if args.html:
        out = _output(args.html, "--html")
        scene = _view_scene(args, RecordingWindow())  # no server: the page is built here
        try:
            scene.write_html(out)  # type: ignore[attr-defined]
        except OSError as exc:
            raise OSError(exc.errno, _write_error(exc, str(out))) from None
        print(f"wrote {out} (open it in a browser; no server needed)")
        return 0
    scene = _view_scene(args, None)
    print(f"meshcat viewer (127.0.0.1 only): {scene.url()}")  # type: ignore[attr-defined]

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt  # SIGTERM stops the server as Ctrl-C does

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        if not args.no_wait:
            print("serving until Ctrl-C", flush=True)
            while True:
                time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        scene.close()  # type: ignore[attr-defined]
    return 0


def _cmd_screenshot(args: argparse.Namespace) -> int:
    from .screenshot import screenshot
    from .viewer import RecordingWindow

    width, height = _size(args.size)
    if not args.out.lower().endswith(".png"):
        raise CLIError(f"--out {args.out}: the screenshot is a PNG file, name it *.png")
    out = _output(args.out, "--out")
    keep = _output(args.html, "--html") if args.html else None
    with tempfile.TemporaryDirectory(prefix="k1207-page-") as tmp:
        page = keep if keep is not None else Path(tmp) / "scene.html"
        try:
            _view_scene(args, RecordingWindow(), grid=args.grid).write_html(page)  # type: ignore[attr-defined]
        except OSError as exc:
            raise OSError(exc.errno, _write_error(exc, str(page))) from None
        try:
            print(f"wrote {screenshot(page, out, size=(width, height))}")
        except (FileNotFoundError, RuntimeError, subprocess.TimeoutExpired) as exc:
            _warn(args, "error", str(exc))
            return 2
    return 0


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError as exc:
        raise CLIError(f"--size expects WIDTHxHEIGHT in pixels, e.g. 1200x900, got {text!r}") from exc
    if not (0 < width <= 10_000 and 0 < height <= 10_000):
        raise CLIError(f"--size expects pixel counts 1 … 10000, got {text!r}")
    return width, height


def _q_arguments(p: argparse.ArgumentParser) -> None:
    """--q (default: a configuration inside the arm's limits, see :func:`default_q`) and --deg."""
    p.add_argument(
        "--q",
        metavar="q1,…,q7",
        help=f"joint angles, radians unless --deg (default: K-1207 {','.join(map(str, SAMPLE_Q))}; "
        "Panda its ready pose 0,-π/4,0,-3π/4,0,π/2,π/4; --urdf the middle of the joint limits)",
    )
    p.add_argument("--deg", action="store_true", help="--q is in degrees")


def _scene_arguments(p: argparse.ArgumentParser) -> None:
    _q_arguments(p)
    add_arm_arguments(p)


def _cmd_validate(args: argparse.Namespace) -> int:
    from .consumers import UrdfChain
    from .validate import validate_k1207, validate_urdf

    frames = [f for f in args.frames.replace(" ", "").split(",") if f] if args.frames else None
    sew_points = any(getattr(args, k) for k in ("shoulder", "elbow", "wrist"))
    if args.urdf or args.panda:
        if args.zero_offset:
            raise CLIError("--zero-offset applies to the K-1207, not to --urdf FILE or --panda")
        arm = None
        if args.urdf:
            _check_urdf_file(args.urdf)
        if args.panda or sew_points:  # ψ and J^ψ too, on the arm's S, E, W
            if args.urdf and not args.end_effector:
                args.end_effector = UrdfChain.read(args.urdf, args.lock).deepest_leaf()
            arm = arm_from_args(args)
        path = arm.urdf_path if arm is not None else args.urdf
        assert path is not None  # --urdf or --panda
        subject = "k1207 validate --panda" if args.panda else None
        report = validate_urdf(
            path, args.n, args.seed, frames, args.end_effector, arm=arm, locked_joints=args.lock, subject=subject
        )
    else:
        if args.frames or args.end_effector or sew_points or args.lock:
            raise CLIError(
                "--frames, --end-effector, --shoulder, --elbow, --wrist and --lock need --urdf FILE (or --panda)"
            )
        if args.sew != "conventional":
            raise CLIError("--sew stereographic needs --urdf or --panda (the K-1207 report is eq. 6)")
        report = validate_k1207(args.n, args.seed, args.zero_offset)
    print(report.to_json() if args.json else report.table())
    return 0 if report.passed and not (args.strict and report.skipped) else 1


DESCRIPTION = """\
Kinematics of the Robotics Research K-1207 7R arm (Kreutz-Delgado, Long and Seraji) and of any
7-DOF arm with shoulder, elbow and wrist points: forward kinematics, Jacobians in the paper's
[omega; v] row order, the elbow angle psi, J^psi and the augmented Jacobian J^A, inverse
kinematics, self-motion, a meshcat viewer and a cross-library validation. Metres and radians.
Negative values may follow an option after a space (--q -0.1,0.2,...)."""

EPILOG = """\
examples:
  k1207 fk --q 0.3,-0.6,0.4,1.2,-0.5,0.7,0.2     0T7, 0J7, psi, J^psi, J^A and the margins
  k1207 fk --panda --json                        the same for the Franka Panda, as JSON
  k1207 ik --xyz 0.5,0,0.3 --rpy 0,1.2,0 --psi 0.5
  k1207 view --html out/k1207.html               a standalone viewer page
  k1207 validate --n 100                         every implementation against Pinocchio

Run k1207 <command> --help for the options of one command."""


def subcommand(sub: argparse._SubParsersAction, name: str, summary: str, details: str = "") -> argparse.ArgumentParser:
    """A subcommand whose --help starts with ``summary`` (and ``details``), as ``k1207 --help`` lists it.

    Its errors (argparse's and :class:`CLIError`) print its own usage; ``args._prog`` names it in
    warnings and notes.
    """
    description = f"{summary[0].upper()}{summary[1:]}." + (f" {details}" if details else "")
    p = sub.add_parser(name, help=summary, description=description)
    p.set_defaults(_parser=p, _prog=p.prog, extras=())
    return p


# more subcommands: each function gets the subparsers action and adds its parser with subcommand
_REGISTERED: list[Callable[[argparse._SubParsersAction], object]] = []


def register_subcommand(add: Callable[[argparse._SubParsersAction], object]) -> Callable[..., object]:
    """Register ``add(subparsers)``, called by :func:`build_parser` after the built-in subcommands."""
    _REGISTERED.append(add)
    return add


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="k1207", description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"k1207 {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="<command>")

    p = subcommand(sub, "urdf", "print or write the URDF generated from Table 1", "Link frame link_i is D-H frame F_i.")
    p.add_argument("--zero-offset", action="store_true", help="the zero-offset arm (a1 … a6 = 0)")
    p.add_argument(
        "--limit",
        action="append",
        default=[],
        metavar="JOINT=LO,HI",
        help="joint range in rad, e.g. joint_2=-1.5,1.5 (repeatable; the others keep the placeholder ±π)",
    )
    p.add_argument(
        "-o", "--output", metavar="FILE", help="write to FILE instead of standard output (its directory must exist)"
    )
    p.set_defaults(func=_cmd_urdf)

    p = subcommand(
        sub,
        "fk",
        "print 0T7, ^0J7, ψ, J^ψ, J^A and the margins at a configuration",
        "Jacobian rows are [ω; v] (the paper's eq. 7). For another arm, 0T7 and 0J7 are those of its end effector. "
        "When ψ is undefined the output says why and still gives the rest. The table ends with the k1207 ik "
        "command for the same pose (--xyz, --rpy); --json gives the pose as T, xyz, rpy and quat (w, x, y, z).",
    )
    _q_arguments(p)
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    add_arm_arguments(p)
    p.set_defaults(func=_cmd_fk)

    p = subcommand(
        sub,
        "ik",
        "joint angles for an end-effector pose 0T7 and an elbow angle psi",
        "The pose is --T (16 numbers), or --xyz with --rpy or --quat. Exit status 1 when no solution is found "
        "(the reason is printed).",
    )
    pose_arguments(p)
    p.add_argument("--psi", required=True, type=_finite, help="elbow angle (radians unless --deg; wrapped to (−π, π])")
    p.add_argument("--q0", metavar="q1,…,q7", help="initial guess (default: deterministic seeds)")
    p.add_argument(
        "--all",
        action="store_true",
        help="every configuration inside the joint limits (k1207.solutions.ik_all), one row each with its "
        "residual; exit status 1 when there is none",
    )
    p.add_argument(
        "--tol", type=_float_in(0.0, 1.0, low_open=True), default=1e-12, help="success threshold per residual (m, rad)"
    )
    p.add_argument("--deg", action="store_true", help="--psi, --rpy and --q0 in degrees (q also printed in degrees)")
    p.add_argument("--json", action="store_true", help="JSON instead of text (non-finite numbers are written as null)")
    add_arm_arguments(p)
    p.set_defaults(func=_cmd_ik)

    p = subcommand(
        sub,
        "self-motion",
        "sweep psi over the self-motion manifold of 0T7(q); optional plot of every loop",
        "psi runs over linspace(-pi, pi, n), continued up and down from psi(q) on the branch of q. "
        "The table shows about 13 of the n samples, psi and q in radians (degrees with --deg); --json has all.",
    )
    _q_arguments(p)
    p.add_argument(
        "--n",
        type=_int_in(2, 100_000),
        default=181,
        help="psi samples on [-pi, pi] (2 … 100000, default 181)",
    )
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="plot every self-motion loop of the pose in the (psi, joint angle) plane: folds marked, the loop of "
        "--q highlighted, feasible psi shaded, smin(J^A) along each loop (extra 'plot')",
    )
    p.add_argument("--json", action="store_true", help="JSON instead of a table (unreached samples are null)")
    add_arm_arguments(p)
    p.set_defaults(func=_cmd_self_motion)
    p = subcommand(
        sub,
        "view",
        "meshcat viewer: the arm, S, E, W, plane SEW, the vertical plane and ψ",
        "Live on 127.0.0.1 until Ctrl-C, or a standalone page with --html (extra 'viewer').",
    )
    _scene_arguments(p)
    p.add_argument("--html", metavar="FILE", help="write a standalone page instead of starting a server")
    p.add_argument("--no-wait", action="store_true", help="return at once instead of serving until Ctrl-C")
    p.add_argument(
        "--animate-joint", type=_int_in(1, 7), metavar="J", help="animate a sweep of joint J (1 … 7) about --q"
    )
    p.add_argument(
        "--self-motion", action="store_true", help="animate the elbow swinging at the fixed pose 0T_ee(q) (ψ ± --sweep)"
    )
    p.add_argument(
        "--sweep",
        type=_float_in(0.0, math.pi, low_open=True),
        default=0.6,
        help="amplitude of the joint or ψ swing in rad, (0, π] (default 0.6)",
    )
    p.add_argument(
        "--frames",
        type=_int_in(2, MAX_FRAMES),
        default=60,
        help=f"frames of the animation, 2 … {MAX_FRAMES} (default 60)",
    )
    p.add_argument(
        "--fps", type=_float_in(0.0, 240.0, low_open=True), default=20.0, help="frames per second (default 20)"
    )
    p.add_argument(
        "--repetitions", type=_int_in(1, 1000), default=1, help="times the animation plays, 1 … 1000 (default 1)"
    )
    p.set_defaults(func=_cmd_view, extras=("viewer",))

    p = subcommand(
        sub,
        "screenshot",
        "render the viewer page to PNG with headless Chromium",
        "Takes the options of k1207 view (extra 'viewer').",
    )
    _scene_arguments(p)
    p.add_argument("--out", required=True, metavar="PNG", help="the PNG to write, *.png (its directory must exist)")
    p.add_argument("--html", metavar="FILE", help="also keep the rendered page here")
    p.add_argument("--size", default="1200x900", help="WIDTHxHEIGHT in pixels (default 1200x900)")
    p.add_argument("--grid", action="store_true", help="show meshcat's ground grid (at the base plane z = 0)")
    p.set_defaults(func=_cmd_screenshot, extras=("viewer",))

    p = subcommand(
        sub,
        "validate",
        "compare Pinocchio with every other implementation at random configurations",
        "With --urdf FILE: the poses and Jacobians (at --end-effector, default the deepest leaf link) of any "
        "URDF across the consumer libraries; add --shoulder, --elbow, --wrist (a 7-DOF arm, --lock extra "
        "joints) to compare ψ and J^ψ too. --panda: the same for the Franka Panda. Exit status 1 when a "
        "check fails (with --strict also when a backend is not installed). Extra 'validate'.",
    )
    p.add_argument("--n", type=int, default=1000, help="number of random configurations, at least 1 (default 1000)")
    p.add_argument("--seed", type=_int_in(0, 2**32 - 1), default=1207, help="random seed (default 1207)")
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    p.add_argument("--frames", help="with --urdf: comma-separated links whose poses are compared (default: all)")
    add_arm_arguments(p)
    p.add_argument("--strict", action="store_true", help="exit 1 also when a backend was skipped (CI)")
    p.set_defaults(func=_cmd_validate, extras=("validate",))
    for add in _REGISTERED:
        add(sub)
    return parser


# -- main: argv, extras, errors ---------------------------------------------------------------------

_NEGATIVE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Option strings (of the parser and its subparsers) that take exactly one value."""
    found: set[str] = set()
    for action in parser._actions:
        if action.option_strings and action.nargs is None:
            found.update(action.option_strings)
        if isinstance(action, argparse._SubParsersAction):
            for subparser in set(action.choices.values()):
                found |= _value_options(subparser)
    return found


def _join_negative_values(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """``--q -0.1,0.2`` → ``--q=-0.1,0.2``: argparse would take a value starting with '-' for an option."""
    options = _value_options(parser)
    out: list[str] = []
    k = 0
    while k < len(argv):
        if argv[k] in options and k + 1 < len(argv) and _NEGATIVE.match(argv[k + 1]):
            out.append(f"{argv[k]}={argv[k + 1]}")
            k += 2
        else:
            out.append(argv[k])
            k += 1
    return out


def _missing_module(name: str) -> bool:
    if name.startswith("dist:"):
        from importlib import metadata

        try:
            metadata.distribution(name[5:])
        except metadata.PackageNotFoundError:
            return True
        return False
    if name in sys.modules:
        return sys.modules[name] is None  # None: blocked (e.g. by a test)
    try:
        return importlib.util.find_spec(name) is None
    except (ImportError, ValueError):
        return True


def _missing_extra(args: argparse.Namespace) -> str | None:
    """The one-line message for the first extra this command needs and lacks, or None."""
    needed = list(getattr(args, "extras", ()))
    needed += [x for x, on in (("panda", getattr(args, "panda", False)), ("plot", getattr(args, "plot", None))) if on]
    for extra in needed:
        missing = [m for m in EXTRAS[extra] if _missing_module(m)]
        if missing:
            names = ", ".join("pillow" if m == "PIL" else m.removeprefix("dist:") for m in missing)
            return f"this needs the '{extra}' extra ({names} not installed): pip install 'k1207[{extra}]'"
    return None


class _CompileNotice(logging.Handler):
    """Shows the library's 'compiling kernels …' INFO line on the current sys.stderr."""

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        if message.startswith("compiling kernels"):
            print(f"k1207: {message}", file=sys.stderr, flush=True)


def _show_compile_notice() -> None:
    logger = logging.getLogger("k1207")
    if not any(isinstance(h, _CompileNotice) for h in logger.handlers):
        logger.addHandler(_CompileNotice(logging.INFO))
    if logger.getEffectiveLevel() > logging.INFO:
        logger.setLevel(logging.INFO)


def _silence_stdout() -> None:
    """Point fd 1 at /dev/null so the interpreter's last flush of a dead stdout is quiet."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``k1207 …``; returns the exit status (0 ok, 1 no solution / check failed, 2 usage or input error).

    A closed pipe on standard output (``k1207 fk | head -1``) ends quietly with status 1.
    """
    _show_compile_notice()
    parser = build_parser()
    argv = _join_negative_values(list(sys.argv[1:] if argv is None else argv), parser)
    args, unknown = parser.parse_known_args(argv)
    sub: argparse.ArgumentParser = getattr(args, "_parser", parser)
    prog = getattr(args, "_prog", "k1207")
    if unknown:
        sub.error(f"unrecognized arguments: {' '.join(unknown)}")
    missing = _missing_extra(args)
    if missing:
        print(f"{prog}: error: {missing}", file=sys.stderr)
        return 2
    try:
        status = int(args.func(args))
        sys.stdout.flush()
        return status
    except (CLIError, argparse.ArgumentTypeError) as exc:
        sub.error(str(exc))
    except BrokenPipeError:
        _silence_stdout()
        return 1
    except OSError as exc:
        if exc.filename is None and exc.strerror and exc.strerror.startswith("cannot write"):
            print(f"{prog}: error: {exc.strerror}", file=sys.stderr)
        else:
            print(f"{prog}: error: {_write_error(exc, 'standard output')}", file=sys.stderr)
            _silence_stdout()
        return 2
    except ImportError as exc:  # an optional dependency failed although it is installed
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{prog}: error: out of memory (ask for fewer samples or frames)", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    return 2  # not reached: sub.error exits


from .cli_solutions import add_psi_range_command  # noqa: E402  (they import this module's helpers)
from .cli_track import add_track_command  # noqa: E402

register_subcommand(add_track_command)
register_subcommand(add_psi_range_command)

if __name__ == "__main__":
    sys.exit(main())
