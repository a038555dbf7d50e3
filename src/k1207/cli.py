"""Command-line interface: ``k1207 urdf``, ``k1207 fk``, … (see ``k1207 --help``)."""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .arm import SEWArm
from .urdf import urdf_text

__all__ = ["SAMPLE_Q", "add_arm_arguments", "arm_from_args", "build_parser", "main", "parse_numbers", "parse_q"]

SAMPLE_Q = (0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2)  # rad: a generic configuration, ψ well defined


def parse_numbers(text: str, count: int, option: str) -> np.ndarray:
    """Parse ``count`` comma-separated numbers for ``option``."""
    try:
        values = [float(v) for v in text.replace(" ", "").split(",") if v != ""]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{option} expects {count} comma-separated numbers, got {text!r}") from exc
    if len(values) != count:
        raise argparse.ArgumentTypeError(f"{option} expects {count} comma-separated numbers, got {len(values)}")
    return np.array(values)


def parse_q(text: str, degrees: bool = False) -> np.ndarray:
    """Parse ``q1,…,q7`` into radians, with a message naming the expected form on failure."""
    q = parse_numbers(text, 7, "--q")
    return np.deg2rad(q) if degrees else q


def _cmd_urdf(args: argparse.Namespace) -> int:
    text = urdf_text(zero_offset=args.zero_offset)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as fh:
            fh.write(text)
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
    g.add_argument("--sew", choices=("conventional", "stereographic"), default="conventional", help="the SEW angle ψ")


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
        return SEWArm.from_urdf(
            args.urdf, **frames, sew=args.sew, locked_joints=args.lock, package_dirs=args.package_dir
        )
    return K1207(zero_offset=args.zero_offset, sew=args.sew)


def _cmd_fk(args: argparse.Namespace) -> int:
    from .report import fk_report

    q = parse_q(args.q, args.deg)
    print(fk_report(q, as_json=args.json, arm=arm_from_args(args)))
    return 0


def _cmd_ik(args: argparse.Namespace) -> int:
    import json

    arm = arm_from_args(args)
    T = parse_numbers(args.T, 16, "--T").reshape(4, 4)
    psi = float(np.deg2rad(args.psi) if args.deg else args.psi)
    q0 = None if args.q0 is None else parse_q(args.q0, args.deg)
    r = arm.ik(T, psi, q0=q0, tol=args.tol)
    if args.json:
        print(json.dumps({"arm": repr(arm), **r.as_dict()}, indent=2))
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
    import json

    from .ik import sweep_self_motion

    arm = arm_from_args(args)
    q = parse_q(args.q, args.deg)
    sweep = sweep_self_motion(arm, q, n=args.n)
    if args.plot:
        from .plot import plot_self_motion

        title = f"{arm!r}\nself-motion of 0T7(q), q = ({', '.join(f'{v:.2f}' for v in q)}) rad"
        plot_self_motion(sweep, args.plot, title=title)
    if args.json:
        print(json.dumps({"arm": repr(arm), **sweep.as_dict()}, indent=2))
    else:
        print(f"{arm!r}: self-motion from psi = {sweep.psi_start:+.6f} rad, {len(sweep.psis)} samples of psi")
        print("psi [deg]   " + " ".join(f"{'q' + str(j + 1):>9}" for j in range(7)) + "  manipul.  smin(J^A)")
        step = max(1, (len(sweep.psis) - 1) // 12)
        for k in range(0, len(sweep.psis), step):
            row = " ".join(f"{v:+9.4f}" for v in sweep.q[k])
            measures = f"{sweep.manipulability[k]:8.5f}  {sweep.sigma_min_augmented[k]:9.5f}"
            print(f"{np.rad2deg(sweep.psis[k]):+9.2f}  {row}  {measures}")
        for message in sweep.stopped:
            print(message)
        if args.plot:
            print(f"plot written to {args.plot}")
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

    q = parse_q(args.q, args.deg)
    scene = SEWScene(arm_from_args(args), viewer=viewer, grid=grid)
    pose = scene.show(q)
    scene.fit_camera()
    print(f"q = [{', '.join(f'{v:+.6f}' for v in q)}] rad")
    print(pose.caption)
    if getattr(args, "animate_joint", None) is not None and getattr(args, "self_motion", False):
        raise ValueError("--animate-joint and --self-motion are two different animations: choose one")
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
        scene = _view_scene(args, RecordingWindow())  # no server: the page is built here
        print(f"wrote {scene.write_html(args.html)} (open it in a browser; no server needed)")
        return 0
    scene = _view_scene(args, None)
    print(f"meshcat viewer (127.0.0.1 only): {scene.url()}")

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt  # SIGTERM stops the server as Ctrl-C does

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        if not args.no_wait:
            print("serving until Ctrl-C")
            while True:
                time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        scene.close()
    return 0


def _cmd_screenshot(args: argparse.Namespace) -> int:
    from .screenshot import screenshot
    from .viewer import RecordingWindow

    width, height = _size(args.size)
    with tempfile.TemporaryDirectory(prefix="k1207-page-") as tmp:
        page = Path(args.html) if args.html else Path(tmp) / "scene.html"
        _view_scene(args, RecordingWindow(), grid=args.grid).write_html(page)
        try:
            print(f"wrote {screenshot(page, args.out, size=(width, height))}")
        except (FileNotFoundError, RuntimeError, subprocess.TimeoutExpired) as exc:
            print(f"k1207: error: {exc}", file=sys.stderr)
            return 2
    return 0


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--size expects WIDTHxHEIGHT in pixels, e.g. 1200x900, got {text!r}") from exc
    if width <= 0 or height <= 0:
        raise argparse.ArgumentTypeError(f"--size expects positive pixel counts, got {text!r}")
    return width, height


def _q_arguments(p: argparse.ArgumentParser) -> None:
    """--q (default: the sample configuration) and --deg."""
    p.add_argument(
        "--q",
        metavar="q1,…,q7",
        default=",".join(map(str, SAMPLE_Q)),
        help=f"joint angles, radians unless --deg (default {','.join(map(str, SAMPLE_Q))})",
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
            raise argparse.ArgumentTypeError("--zero-offset applies to the K-1207, not to --urdf FILE or --panda")
        arm = None
        if args.panda or sew_points:  # ψ and J^ψ too, on the arm's S, E, W
            if args.urdf and not args.end_effector:
                args.end_effector = UrdfChain.read(args.urdf, args.lock).deepest_leaf()
            arm = arm_from_args(args)
        path = arm.urdf_path if arm is not None else args.urdf
        subject = "k1207 validate --panda" if args.panda else None
        report = validate_urdf(
            path, args.n, args.seed, frames, args.end_effector, arm=arm, locked_joints=args.lock, subject=subject
        )
    else:
        if args.frames or args.end_effector or sew_points or args.lock:
            raise argparse.ArgumentTypeError(
                "--frames, --end-effector, --shoulder, --elbow, --wrist and --lock need --urdf FILE (or --panda)"
            )
        if args.sew != "conventional":
            raise argparse.ArgumentTypeError("--sew stereographic needs --urdf or --panda (the K-1207 report is eq. 6)")
        report = validate_k1207(args.n, args.seed, args.zero_offset)
    print(report.to_json() if args.json else report.table())
    return 0 if report.passed and not (args.strict and report.skipped) else 1


DESCRIPTION = """\
Kinematics of the Robotics Research K-1207 7R arm (Kreutz-Delgado, Long and Seraji) and of any
7-DOF arm with shoulder, elbow and wrist points: forward kinematics, Jacobians in the paper's
[omega; v] row order, the elbow angle psi, J^psi and the augmented Jacobian J^A, inverse
kinematics, self-motion, a meshcat viewer and a cross-library validation. Metres and radians."""

EPILOG = """\
examples:
  k1207 fk --q 0.3,-0.6,0.4,1.2,-0.5,0.7,0.2     0T7, 0J7, psi, J^psi, J^A and the margins
  k1207 fk --panda --json                        the same for the Franka Panda, as JSON
  k1207 ik --T=1,0,0,0.5,0,1,0,0,0,0,1,0.3,0,0,0,1 --psi 0.5
  k1207 view --html out/k1207.html               a standalone viewer page
  k1207 validate --n 100                         every implementation against Pinocchio

Run k1207 <command> --help for the options of one command."""


def _subcommand(sub: argparse._SubParsersAction, name: str, summary: str, details: str = "") -> argparse.ArgumentParser:
    """A subcommand whose --help starts with ``summary`` (and ``details``), as ``k1207 --help`` lists it."""
    description = f"{summary[0].upper()}{summary[1:]}." + (f" {details}" if details else "")
    return sub.add_parser(name, help=summary, description=description)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="k1207", description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="<command>")

    p = _subcommand(
        sub, "urdf", "print or write the URDF generated from Table 1", "Link frame link_i is D-H frame F_i."
    )
    p.add_argument("--zero-offset", action="store_true", help="the zero-offset arm (a1 … a6 = 0)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of standard output")
    p.set_defaults(func=_cmd_urdf)

    p = _subcommand(
        sub,
        "fk",
        "print 0T7, ^0J7, ψ, J^ψ, J^A and the margins at a configuration",
        "Jacobian rows are [ω; v] (the paper's eq. 7). For another arm, 0T7 and 0J7 are those of its end effector. "
        "When ψ is undefined the output says why and still gives the rest.",
    )
    _q_arguments(p)
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    add_arm_arguments(p)
    p.set_defaults(func=_cmd_fk)

    p = _subcommand(
        sub,
        "ik",
        "joint angles for an end-effector pose 0T7 and an elbow angle psi",
        "Exit status 1 when no solution is found (the reason is printed).",
    )
    p.add_argument(
        "--T",
        required=True,
        metavar="r11,…,1",
        help="0T7 as 16 comma-separated numbers, row-major 4x4, metres (write --T=-0.1,… if the first is negative)",
    )
    p.add_argument("--psi", required=True, type=float, help="elbow angle (radians unless --deg)")
    p.add_argument("--q0", metavar="q1,…,q7", help="initial guess (default: deterministic seeds)")
    p.add_argument("--tol", type=float, default=1e-12, help="success threshold per residual (m, rad)")
    p.add_argument("--deg", action="store_true", help="--psi and --q0 in degrees (q also printed in degrees)")
    p.add_argument("--json", action="store_true", help="JSON instead of text")
    add_arm_arguments(p)
    p.set_defaults(func=_cmd_ik)

    p = _subcommand(
        sub,
        "self-motion",
        "sweep psi over the self-motion manifold of 0T7(q); optional plot",
        "psi runs over linspace(-pi, pi, n), continued up and down from psi(q) on the branch of q.",
    )
    _q_arguments(p)
    p.add_argument("--n", type=int, default=181, help="number of psi samples on [-pi, pi] (default 181)")
    p.add_argument("--plot", metavar="FILE.png", help="plot joint angles, manipulability, smin(J^A) vs psi")
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    add_arm_arguments(p)
    p.set_defaults(func=_cmd_self_motion)
    p = _subcommand(
        sub,
        "view",
        "meshcat viewer: the arm, S, E, W, plane SEW, the vertical plane and ψ",
        "Live on 127.0.0.1 until Ctrl-C, or a standalone page with --html.",
    )
    _scene_arguments(p)
    p.add_argument("--html", metavar="FILE", help="write a standalone page instead of starting a server")
    p.add_argument("--no-wait", action="store_true", help="return at once instead of serving until Ctrl-C")
    p.add_argument("--animate-joint", type=int, metavar="J", help="animate a sweep of joint J (1 … 7) about --q")
    p.add_argument(
        "--self-motion", action="store_true", help="animate the elbow swinging at the fixed pose 0T_ee(q) (ψ ± --sweep)"
    )
    p.add_argument("--sweep", type=float, default=0.6, help="amplitude of the joint or ψ swing in rad (default 0.6)")
    p.add_argument("--frames", type=int, default=60, help="frames of the animation (default 60)")
    p.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    p.add_argument("--repetitions", type=int, default=1, help="times the animation plays (default 1)")
    p.set_defaults(func=_cmd_view)

    p = _subcommand(
        sub, "screenshot", "render the viewer page to PNG with headless Chromium", "Takes the options of k1207 view."
    )
    _scene_arguments(p)
    p.add_argument("--out", required=True, metavar="PNG", help="the PNG to write")
    p.add_argument("--html", metavar="FILE", help="also keep the rendered page here")
    p.add_argument("--size", default="1200x900", help="WIDTHxHEIGHT in pixels (default 1200x900)")
    p.add_argument("--grid", action="store_true", help="show meshcat's ground grid")
    p.set_defaults(func=_cmd_screenshot)

    p = _subcommand(
        sub,
        "validate",
        "compare Pinocchio with every other implementation at random configurations",
        "With --urdf FILE: the poses and Jacobians (at --end-effector, default the deepest leaf link) of any "
        "URDF across the consumer libraries; add --shoulder, --elbow, --wrist (a 7-DOF arm, --lock extra "
        "joints) to compare ψ and J^ψ too. --panda: the same for the Franka Panda. Exit status 1 when a "
        "check fails (with --strict also when a backend is not installed).",
    )
    p.add_argument("--n", type=int, default=1000, help="number of random configurations (default 1000)")
    p.add_argument("--seed", type=int, default=1207, help="random seed (default 1207)")
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    p.add_argument("--frames", help="with --urdf: comma-separated links whose poses are compared (default: all)")
    add_arm_arguments(p)
    p.add_argument("--strict", action="store_true", help="exit 1 also when a backend was skipped (CI)")
    p.set_defaults(func=_cmd_validate)
    __import__(f"{__package__}.cli_track", fromlist=["add_track_command"]).add_track_command(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except argparse.ArgumentTypeError as exc:
        parser.error(str(exc))
    except ValueError as exc:
        print(f"k1207: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
