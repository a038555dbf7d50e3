"""``k1207 track``: configuration control along a circle or a line while ψ follows a profile.

Registered by :func:`k1207.cli.build_parser` through :func:`add_track_command`. Imports from
:mod:`k1207.cli` happen inside the functions (``cli`` imports this module).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

__all__ = ["TRACK_Q", "add_track_command", "parse_psi_profile"]

TRACK_Q = (0.52, -0.81, 0.97, 0.89, -1.13, 1.32, 0.63)  # rad: the circle and ψ ± 60° stay regular from here


def parse_psi_profile(text: str, psi0: float, duration: float, degrees: bool = False) -> Any:
    """``hold``, ``ramp:DELTA`` or ``sin:AMPLITUDE,PERIOD`` about ψ(q0) = psi0 (radians unless ``degrees``)."""
    from .control import hold, ramp, sinusoid

    kind, _, rest = text.partition(":")
    try:
        values = [float(v) for v in rest.split(",") if v.strip()] if rest else []
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--psi: numbers expected after ':', got {text!r}") from exc
    scale = np.pi / 180.0 if degrees else 1.0
    if kind == "hold" and not values:
        return hold(psi0)
    if kind == "ramp" and len(values) == 1:
        return ramp(psi0, psi0 + values[0] * scale, 0.0, duration)
    if kind in ("sin", "sinusoid") and len(values) == 2:
        return sinusoid(psi0, values[0] * scale, values[1])
    raise argparse.ArgumentTypeError(
        f"--psi expects hold, ramp:DELTA or sin:AMPLITUDE,PERIOD (angles in {'degrees' if degrees else 'radians'}, "
        f"period in s), got {text!r}"
    )


def add_track_command(sub: Any) -> argparse.ArgumentParser:
    """Add ``track`` to the subparsers of ``k1207``."""
    from .cli import add_arm_arguments, subcommand

    p = subcommand(
        sub,
        "track",
        "configuration control: the end effector on a circle or a line while psi follows a profile",
        "Resolved-rate control on J^A = [0J_ee; J^psi] (task priority, damped least squares, joint limits; "
        "docs/control.md), integrated at --rate Hz from --q. Prints the maximum errors; --plot and --html "
        "draw them and animate the arm.",
    )
    p.add_argument("--q", metavar="q1,…,q7", default=",".join(map(str, TRACK_Q)), help="start configuration")
    p.add_argument("--deg", action="store_true", help="--q and the --psi angles in degrees")
    path = p.add_mutually_exclusive_group()
    path.add_argument("--circle", metavar="R,V", help="circle of radius R m at speed V m/s (default 0.05,0.2)")
    path.add_argument("--line", metavar="DX,DY,DZ", help="straight line by this displacement in m (minimum jerk)")
    p.add_argument("--normal", metavar="NX,NY,NZ", default="0,0,1", help="normal of the circle's plane (F_0)")
    p.add_argument("--psi", default="sin:1.0472,10", help="hold | ramp:DELTA | sin:AMPLITUDE,PERIOD")
    p.add_argument("--duration", type=float, default=10.0, help="seconds (default 10)")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate in Hz (default 1000)")
    p.add_argument("--gain", type=float, default=None, help="feedback gain K in 1/s (default 800)")
    p.add_argument("--plot", metavar="FILE.png", help="errors, psi, joint angles and smin(J^A) against time")
    p.add_argument("--html", metavar="FILE.html", help="a standalone meshcat page animating the arm on the path")
    p.add_argument("--fps", type=float, default=10.0, help="frames per second of the animation (default 10)")
    p.add_argument("--json", action="store_true", help="the summary as JSON")
    add_arm_arguments(p)
    p.set_defaults(func=_cmd_track)
    return p


def _cmd_track(args: argparse.Namespace) -> int:
    from .cli import arm_from_args, parse_numbers, parse_q
    from .control import Circle, ConfigurationController, Line, track

    arm = arm_from_args(args)
    q0 = parse_q(args.q, args.deg)
    if not (np.isfinite(args.duration) and args.duration > 0):
        raise argparse.ArgumentTypeError(f"--duration expects a positive number of seconds, got {args.duration}")
    if not (np.isfinite(args.rate) and args.rate > 0):
        raise argparse.ArgumentTypeError(f"--rate expects a positive frequency in Hz, got {args.rate}")
    dt = 1.0 / args.rate
    t = np.arange(0.0, args.duration + dt / 2, dt)
    T0 = arm.fk(q0)
    if args.line:
        T1 = T0.copy()
        T1[:3, 3] += parse_numbers(args.line, 3, "--line")
        path: Any = Line(T0, T1, args.duration)
        what = f"line by {args.line} m"
    else:
        radius, speed = parse_numbers(args.circle or "0.05,0.2", 2, "--circle")
        path = Circle(T0, radius, speed, args.duration, normal=parse_numbers(args.normal, 3, "--normal"))
        what = f"circle r = {radius:g} m at {speed:g} m/s"
    T_d, _ = path(t)
    psi0 = arm.elbow_angle(q0)
    psi_d, _ = parse_psi_profile(args.psi, psi0, args.duration, args.deg)(t)
    options = {} if args.gain is None else {"gain": args.gain}
    controller = ConfigurationController(arm, **options)
    result = track(arm, q0, t, T_d, psi_d, controller=controller)
    summary = {"arm": repr(arm), "path": what, "psi": args.psi, "rate_hz": args.rate, **result.summary()}
    name = "K-1207" if type(arm).__name__ == "K1207" else type(arm).__name__
    title = f"{name}: {what}, ψ {args.psi} about ψ(q0) = {np.rad2deg(psi0):+.1f}°, {args.rate:g} Hz"
    if args.plot:
        from .control.plot import plot_track

        plot_track(result, args.plot, title=title, epsilon=controller.epsilon)
        summary["plot"] = args.plot
    if args.html:
        summary["html"] = str(_write_animation(arm, result, T_d, args.html, args.fps, title))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(title)
        print(
            f"max errors: pose {summary['max_pose_error']:.2e} (m, rad), "
            f"position {summary['max_position_error_m']:.2e} m, "
            f"orientation {summary['max_orientation_error_rad']:.2e} rad, psi {summary['max_psi_error_rad']:.2e} rad"
        )
        print(
            f"min smin(J^A) {summary['min_sigma_min']:.4f}; damping active in {summary['damped_samples']} and a "
            f"joint limit in {summary['limited_samples']} of {summary['samples']} steps"
        )
        for key in ("plot", "html"):
            if key in summary:
                print(f"wrote {summary[key]}")
    return 0


def _write_animation(arm: Any, result: Any, T_d: np.ndarray, path: str, fps: float, title: str) -> Any:
    """The arm and its SEW plane through the tracked q at ``fps`` (subsampled), with the desired path drawn."""
    import meshcat.geometry as g

    from .viewer import RecordingWindow, SEWScene

    if not (np.isfinite(fps) and fps > 0):
        raise argparse.ArgumentTypeError(f"--fps expects a positive number, got {fps}")
    scene = SEWScene(arm, viewer=RecordingWindow(), title=title)
    step = max(1, round(1.0 / (fps * float(np.median(np.diff(result.t))))))
    points = T_d[::step, :3, 3].T.astype(np.float32)
    scene.viewer["track/path"].set_object(
        g.Line(g.PointsGeometry(points), g.LineBasicMaterial(color=0x00A0A0, linewidth=2))
    )
    scene.animate(result.q[::step], fps=fps)
    scene.fit_camera()
    return scene.write_html(path)
