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


def parse_numbers(text: str, count: int, option: str) -> np.ndarray:
    """Parse ``count`` comma-separated numbers for ``option``."""
    try:
        values = [float(v) for v in text.replace(" ", "").split(",") if v != ""]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{option} expects {count} comma-separated numbers, got {text!r}") from exc
    if len(values) != count:
        raise argparse.ArgumentTypeError(f"{option} expects {count} comma-separated numbers, got {len(values)}")
    return np.array(values)


def _cmd_ik(args: argparse.Namespace) -> int:
    import json

    from .robot import K1207

    arm = K1207(zero_offset=args.zero_offset)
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
    from .robot import K1207

    arm = K1207(zero_offset=args.zero_offset)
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

    p = sub.add_parser("ik", help="joint angles for an end-effector pose 0T7 and an elbow angle psi")
    p.add_argument(
        "--T",
        required=True,
        help="0T7 as 16 comma-separated numbers, row-major 4x4, metres (write --T=-0.1,… if the first is negative)",
    )
    p.add_argument("--psi", required=True, type=float, help="elbow angle (radians unless --deg)")
    p.add_argument("--q0", help="initial guess q1,…,q7 (default: deterministic seeds)")
    p.add_argument("--tol", type=float, default=1e-12, help="success threshold per residual (m, rad)")
    p.add_argument("--deg", action="store_true", help="--psi and --q0 in degrees (q also printed in degrees)")
    p.add_argument("--zero-offset", action="store_true", help="the zero-offset arm")
    p.add_argument("--json", action="store_true", help="JSON instead of text")
    p.set_defaults(func=_cmd_ik)

    p = sub.add_parser("self-motion", help="sweep psi over the self-motion manifold of 0T7(q); optional plot")
    p.add_argument("--q", default=",".join(map(str, SAMPLE_Q)), help="q1,…,q7 (radians unless --deg)")
    p.add_argument("--n", type=int, default=181, help="number of psi samples on [-pi, pi] (default 181)")
    p.add_argument("--plot", metavar="FILE.png", help="plot joint angles, manipulability, smin(J^A) vs psi")
    p.add_argument("--deg", action="store_true", help="--q is in degrees")
    p.add_argument("--zero-offset", action="store_true", help="the zero-offset arm")
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    p.set_defaults(func=_cmd_self_motion)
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
