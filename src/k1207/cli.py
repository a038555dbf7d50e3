"""Command-line interface: ``k1207 urdf``, ``k1207 fk``, … (see ``k1207 --help``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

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


def _cmd_validate(args: argparse.Namespace) -> int:
    from .validate import validate_k1207, validate_urdf

    if args.urdf:
        if args.zero_offset:
            raise argparse.ArgumentTypeError("--zero-offset applies to the K-1207, not to --urdf FILE")
        frames = [f for f in args.frames.replace(" ", "").split(",") if f] if args.frames else None
        report = validate_urdf(args.urdf, args.n, args.seed, frames, args.end_effector)
    else:
        if args.frames or args.end_effector:
            raise argparse.ArgumentTypeError("--frames and --end-effector need --urdf FILE")
        report = validate_k1207(args.n, args.seed, args.zero_offset)
    print(report.to_json() if args.json else report.table())
    return 0 if report.passed and not (args.strict and report.skipped) else 1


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

    p = sub.add_parser("validate", help="compare Pinocchio with every other implementation at random configurations")
    p.add_argument("--n", type=int, default=1000, help="number of random configurations (default 1000)")
    p.add_argument("--seed", type=int, default=1207, help="random seed (default 1207)")
    p.add_argument("--zero-offset", action="store_true", help="the zero-offset arm")
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    p.add_argument("--urdf", metavar="FILE", help="compare the consumers of this URDF instead of the K-1207")
    p.add_argument("--frames", help="with --urdf: comma-separated links whose poses are compared (default: all)")
    p.add_argument("--end-effector", help="with --urdf: link of the Jacobians (default: the deepest leaf link)")
    p.add_argument("--strict", action="store_true", help="exit 1 also when a backend was skipped (CI)")
    p.set_defaults(func=_cmd_validate)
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
