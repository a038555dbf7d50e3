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

from .urdf import urdf_text

__all__ = ["main"]

SAMPLE_Q = (0.3, -0.6, 0.4, 1.2, -0.5, 0.7, 0.2)  # rad: a generic configuration, ψ well defined


def parse_q(text: str, degrees: bool = False) -> np.ndarray:
    """Parse ``q1,…,q7`` into radians, with a message naming the expected form on failure."""
    try:
        values = [float(v) for v in text.replace(" ", "").split(",") if v != ""]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--q expects 7 comma-separated numbers, got {text!r}") from exc
    if len(values) != 7:
        raise argparse.ArgumentTypeError(f"--q expects 7 comma-separated numbers, got {len(values)}")
    q = np.array(values)
    return np.deg2rad(q) if degrees else q


def _cmd_urdf(args: argparse.Namespace) -> int:
    text = urdf_text(zero_offset=args.zero_offset)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)
    return 0


def _cmd_fk(args: argparse.Namespace) -> int:
    from .report import fk_report

    q = parse_q(args.q, args.deg)
    print(fk_report(q, zero_offset=args.zero_offset, as_json=args.json))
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
    from .robot import K1207
    from .viewer import SEWScene

    q = parse_q(args.q, args.deg)
    scene = SEWScene(K1207(zero_offset=args.zero_offset), viewer=viewer, grid=grid)
    pose = scene.show(q)
    scene.fit_camera()
    print(f"q = [{', '.join(f'{v:+.6f}' for v in q)}] rad")
    print(pose.caption)
    if getattr(args, "animate_joint", None) is not None:
        qs = _joint_sweep(q, args.animate_joint, args.sweep, args.frames)
        scene.animate(qs, fps=args.fps, repetitions=args.repetitions)
        print(f"animation: joint {args.animate_joint} ±{args.sweep} rad, {args.frames} frames at {args.fps} fps")
    return scene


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


def _scene_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--q", default=",".join(map(str, SAMPLE_Q)), help="q1,…,q7 (radians unless --deg)")
    p.add_argument("--deg", action="store_true", help="--q is in degrees")
    p.add_argument("--zero-offset", action="store_true", help="the zero-offset arm")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="k1207", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("urdf", help="print or write the URDF generated from Table 1")
    p.add_argument("--zero-offset", action="store_true", help="the zero-offset arm (a1 … a6 = 0)")
    p.add_argument("-o", "--output", help="write to FILE instead of standard output")
    p.set_defaults(func=_cmd_urdf)

    p = sub.add_parser("fk", help="print 0T7, ^0J7, ψ, J^ψ, J^A and the margins at a configuration")
    p.add_argument("--q", default=",".join(map(str, SAMPLE_Q)), help="q1,…,q7 (radians unless --deg)")
    p.add_argument("--deg", action="store_true", help="--q is in degrees")
    p.add_argument("--zero-offset", action="store_true", help="the zero-offset arm")
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    p.set_defaults(func=_cmd_fk)

    p = sub.add_parser("view", help="meshcat viewer: the arm, S, E, W, plane SEW, the vertical plane and ψ")
    _scene_arguments(p)
    p.add_argument("--html", metavar="FILE", help="write a standalone page instead of starting a server")
    p.add_argument("--no-wait", action="store_true", help="return at once instead of serving until Ctrl-C")
    p.add_argument("--animate-joint", type=int, metavar="J", help="animate a sweep of joint J (1 … 7) about --q")
    p.add_argument("--sweep", type=float, default=0.6, help="sweep amplitude in rad (default 0.6)")
    p.add_argument("--frames", type=int, default=60, help="frames of the animation (default 60)")
    p.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    p.add_argument("--repetitions", type=int, default=1, help="times the animation plays (default 1)")
    p.set_defaults(func=_cmd_view)

    p = sub.add_parser("screenshot", help="render the viewer page to PNG with headless Chromium")
    _scene_arguments(p)
    p.add_argument("--out", required=True, metavar="PNG", help="the PNG to write")
    p.add_argument("--html", metavar="FILE", help="also keep the rendered page here")
    p.add_argument("--size", default="1200x900", help="WIDTHxHEIGHT in pixels (default 1200x900)")
    p.add_argument("--grid", action="store_true", help="show meshcat's ground grid")
    p.set_defaults(func=_cmd_screenshot)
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
