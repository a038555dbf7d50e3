"""Command-line interface: ``k1207 urdf``, ``k1207 fk``, … (see ``k1207 --help``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from .arm import SEWArm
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


def add_arm_arguments(p: argparse.ArgumentParser) -> None:
    """Options choosing the arm: the K-1207 (default), ``--panda``, or ``--urdf FILE`` with S, E, W frames."""
    g = p.add_argument_group("arm (default: the K-1207)")
    g.add_argument("--zero-offset", action="store_true", help="the zero-offset K-1207")
    g.add_argument("--panda", action="store_true", help="the Franka Panda from example-robot-data (extra 'panda')")
    g.add_argument("--urdf", metavar="FILE", help="any 7-DOF arm from a URDF; needs the four frame options below")
    g.add_argument("--shoulder", metavar="LINK", help="link whose origin is S (with --urdf)")
    g.add_argument("--elbow", metavar="LINK", help="link whose origin is E (with --urdf)")
    g.add_argument("--wrist", metavar="LINK", help="link whose origin is W (with --urdf)")
    g.add_argument("--end-effector", metavar="LINK", help="end-effector link (with --urdf)")
    g.add_argument("--lock", metavar="JOINT", action="append", default=[], help="joint to lock (repeatable, --urdf)")
    g.add_argument("--package-dir", metavar="DIR", action="append", default=[], help="package:// root (--urdf)")
    g.add_argument("--sew", choices=("conventional", "stereographic"), default="conventional", help="the SEW angle ψ")


def arm_from_args(args: argparse.Namespace) -> SEWArm:
    """The arm the options of :func:`add_arm_arguments` describe (ValueError naming what is missing)."""
    from .robot import K1207

    if args.urdf and args.panda:
        raise ValueError("give either --urdf or --panda, not both")
    if args.panda:
        from .arms import panda

        return panda(sew=args.sew)
    if args.urdf:
        frames = {k: getattr(args, k) for k in ("shoulder", "elbow", "wrist", "end_effector")}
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
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    add_arm_arguments(p)
    p.set_defaults(func=_cmd_fk)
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
