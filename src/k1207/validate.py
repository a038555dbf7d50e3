"""``k1207 validate``: one report showing that every implementation of the kinematics agrees.

For N random configurations the reference, Pinocchio (``K1207(backend="pinocchio")``), is
compared with independent routes: the package's own D-H iteration (eq. 1, eq. 7), the compiled
kernels that ``K1207()`` uses by default (:mod:`k1207.kernels`), the URDF as read
by yourdfpy, MuJoCo and roboticstoolbox-python, a roboticstoolbox ``DHRobot`` built from Table 1,
the paper's closed forms (eqs. 11–16) and central finite differences. ``--urdf FILE`` runs the
same pose/Jacobian comparison for any URDF across the consumer libraries and, given the links of
S, E, W (an :class:`~k1207.SEWArm`; ``--panda``), ψ and J^ψ from each library's S, E, W.

Tolerances (the error is the largest absolute entry difference, metres or radians):

* :data:`TOL_EXACT` = 1e-12 for every double-precision route (the D-H iteration, closed forms,
  yourdfpy, roboticstoolbox, MuJoCo). The quantities are O(1) (the arm reaches ~1.2 m), each route
  accumulates a few ulp per joint, so agreement is ~1e-15; 1e-12 leaves a factor ~1000 and still
  catches any wrong sign, offset or convention, which shows up at 1e-3 or more. MuJoCo goes
  through quaternions (body orientations are composed as unit quaternions and converted to xmat);
  measured over 1000 configurations it stays within 3e-15 of Pinocchio, so it shares 1e-12.
* ψ and J^ψ are compared only where ψ is well conditioned: ‖p‖ ≥ 5 cm (E off the line SW),
  ‖w × V̂‖ ≥ 5 cm (W off the vertical through S) and ‖w‖ ≥ 10 cm (:data:`PSI_MARGIN`,
  :data:`PSI_MIN_REACH`). Rounding in eq. 20 is amplified by (1 + ‖e‖/‖w‖)/‖p‖ + 1/‖w × V̂‖, so
  near the undefined sets two correct routes differ by far more than 1e-12 (1e-7 was seen with W
  folded onto S on the zero-offset arm): a property of ψ, not an implementation error. The count
  used is reported per check. J^ψ's tolerance is 1e-12 times its largest entry (up to ~50), since
  its rounding error is relative.
* Central differences with step :data:`FD_STEP` h = 1e-6: :func:`fd_tolerance` is 10 × (truncation
  T h²/6 + rounding 16 ε R / 2h). For ^0J_7, ^7J_7 every column is a rotation about one axis, so
  all derivatives of a position are bounded by the lever arm: T = R = reach (1 m + Σ|a|, |d|).
  For J^ψ, with s its largest entry, T = 6 s³ and R = s: measured over h = 1e-7 … 1e-3, the
  truncation error is ≈ s³ h² and the rounding error ≈ 16 ε s / 2h. Measured errors at h = 1e-6:
  ~3e-10 (Jacobians), ~4e-8 (J^ψ); any real mistake is ≥ 1e-4.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import dh
from . import elbow as _elbow
from .angles import wrap_angles
from .consumers import (
    BackendUnavailable,
    NotProvided,
    UrdfChain,
    import_backend,
    open_consumer,
    package_version,
)
from .sew import psi_jacobian, sew_geometry
from .spatial import omega_v
from .urdf import urdf_text

__all__ = [
    "FD_STEP",
    "PSI_MARGIN",
    "TOL_EXACT",
    "Check",
    "Skipped",
    "ValidationReport",
    "fd_tolerance",
    "validate_k1207",
    "validate_urdf",
]

Array = NDArray[np.float64]
Rows = NDArray[Any]  # row indices or masks into the configurations

TOL_EXACT = 1e-12  # double-precision routes: ~1e-15 observed, see module docstring
PSI_MARGIN = 0.05  # m: ψ, J^ψ compared where ‖p‖ and the distance of W from the vertical through S exceed it
PSI_MIN_REACH = 0.10  # m: … and where ‖w‖ = |SW| exceeds it
FD_STEP = 1e-6  # rad (m for prismatic joints)
_EPS = float(np.finfo(np.float64).eps)
REFERENCE = "pinocchio"
SEW = (1, 4, 7)  # S = O_1, E = O_4, W = O_7


def fd_tolerance(h: float, truncation: float, rounding: float) -> float:
    """Bound on the central-difference error at step h, with a safety factor of 10.

    ``truncation`` bounds the third derivative (error ≤ truncation·h²/6); ``rounding`` is the scale
    of the differenced function, whose evaluation carries ≲ 16 ε·rounding of noise (divided by 2h).
    """
    return 10.0 * (truncation * h**2 / 6 + rounding * 16 * _EPS / (2 * h))


@dataclass(frozen=True)
class Check:
    """One comparison: the largest absolute difference of ``quantity`` between the reference and ``against``."""

    quantity: str
    against: str
    max_abs_error: float
    tolerance: float
    configurations: int
    note: str = ""
    reference: str = REFERENCE

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.max_abs_error) and self.max_abs_error <= self.tolerance)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["passed"] = self.passed
        d["max_abs_error"] = self.max_abs_error if np.isfinite(self.max_abs_error) else None
        return d


@dataclass(frozen=True)
class Skipped:
    """A backend that could not run, and why (with the install hint when it is missing)."""

    against: str
    reason: str


@dataclass
class ValidationReport:
    configurations: int
    seed: int
    subject: str
    urdf: str
    checks: list[Check] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    versions: dict[str, str] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)
    reference_arm: str = ""  # repr of the arm the reference values came from (its Pinocchio path)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def to_dict(self) -> dict[str, Any]:
        return {
            "configurations": self.configurations,
            "seed": self.seed,
            "subject": self.subject,
            "urdf": self.urdf,
            "reference_arm": self.reference_arm,
            "passed": self.passed,
            "checks": [c.to_dict() for c in self.checks],
            "skipped": [asdict(s) for s in self.skipped],
            "versions": self.versions,
            "notes": self.notes,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def table(self) -> str:
        """The report as a readable table."""
        head = ("quantity", "against", "configs", "max |error|", "tolerance", "result", "how")
        rows = [
            (
                c.quantity,
                c.against,
                str(c.configurations),
                f"{c.max_abs_error:.1e}",
                f"{c.tolerance:.0e}",
                "ok" if c.passed else "FAIL",
                c.note,
            )
            for c in self.checks
        ]
        widths = [max(len(r[k]) for r in [head, *rows]) for k in range(len(head))]
        fmt = "  ".join(f"{{:{'>' if k in (2, 3, 4) else '<'}{w}}}" for k, w in enumerate(widths))
        lines = [
            f"{self.subject}: {self.configurations} random configurations, seed {self.seed}",
            f"reference: {REFERENCE} {self.versions.get(REFERENCE, '')}; URDF: {self.urdf}",
            *([f"reference arm: {self.reference_arm}"] if self.reference_arm else []),
            "",
            fmt.format(*head).rstrip(),
            fmt.format(*("-" * w for w in widths)),
        ]
        lines += [fmt.format(*r).rstrip() for r in rows]
        if self.skipped:
            lines += ["", "skipped:"] + [f"  {s.against}: {s.reason}" for s in self.skipped]
        if self.notes:
            lines += ["", "notes:"] + [f"  {k}: {v}" for k, v in self.notes.items()]
        lines.append("")
        lines.append("versions: " + ", ".join(f"{k} {v}" for k, v in self.versions.items()))
        failed = sum(not c.passed for c in self.checks)
        total = len(self.checks)
        verdict = f"{total} checks, all passed" if not failed else f"{failed} of {total} checks FAILED"
        lines.append(verdict + (f", {len(self.skipped)} backend(s) skipped" if self.skipped else ""))
        return "\n".join(lines)


# -- comparison helpers ---------------------------------------------------------------------------


def _wrapped(x: Array) -> Array:
    """Angles to (−π, π] (k1207.angles)."""
    return wrap_angles(x)


def _max_abs(a: Array, b: Array, angle: bool = False) -> float:
    diff = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    if angle:
        diff = _wrapped(diff)  # ψ differences modulo 2π
    if diff.size == 0:
        return 0.0
    return float(np.max(np.abs(diff))) if np.all(np.isfinite(diff)) else float("inf")


@dataclass
class _Run:
    """A backend's results collected into checks against the reference arrays."""

    reference: dict[str, Array]
    masks: dict[str, Array]
    against: str
    checks: list[Check] = field(default_factory=list)

    def _keep(self, quantity: str, rows: Rows) -> Array:
        return self.masks.get(quantity, np.ones(len(self.reference[quantity]), dtype=bool))[rows]

    def scale(self, quantity: str, rows: Rows) -> float:
        """max(1, largest |entry|) of the reference at the compared configurations."""
        ref = self.reference[quantity][rows][self._keep(quantity, rows)]
        return max(1.0, float(np.max(np.abs(ref)))) if ref.size else 1.0

    def add(self, quantity: str, value: Array, rows: Rows, tolerance: float | None = None, note: str = "") -> None:
        """Compare ``value`` (computed at configurations ``rows``) with the reference there.

        The default tolerance is TOL_EXACT, times :meth:`scale` for J^ψ (its rounding is relative).
        """
        rows = np.asarray(rows)
        if tolerance is None:
            tolerance = TOL_EXACT * (self.scale(quantity, rows) if quantity == "J_psi" else 1.0)
        keep = self._keep(quantity, rows)
        ref = self.reference[quantity][rows][keep]
        err = _max_abs(ref, np.asarray(value)[keep], angle=quantity == "psi")
        self.checks.append(Check(quantity, self.against, err, tolerance, int(keep.sum()), note))


def _sew_geometry(frames: Array, vertical: Array, tolerances: _elbow.ElbowTolerances) -> _elbow.ElbowGeometry:
    """ψ geometry from link poses (…, 8, 4, 4): S = O_1, E = O_4, W = O_7."""
    S, E, W = (frames[..., i, :3, 3] for i in SEW)
    return _elbow.elbow_geometry(S, E, W, vertical, tolerances)


def _central_differences(fk: Callable[[Array], Array], Q: Array, h: float) -> tuple[Array, Array]:
    """fk at Q ± h e_j for every joint j: two arrays (N, n, …) (plus, minus)."""
    n = Q.shape[1]
    step = h * np.eye(n)
    plus = fk((Q[:, None, :] + step).reshape(-1, n))
    minus = fk((Q[:, None, :] - step).reshape(-1, n))
    shape = (len(Q), n, *plus.shape[1:])
    return plus.reshape(shape), minus.reshape(shape)


def _fd_jacobians(T: Array, plus: Array, minus: Array, h: float) -> tuple[Array, Array]:
    """^0J and ^eJ [ω; v] of the frame with poses T (N, 4, 4) from poses at q ± h e_j (N, n, 4, 4)."""
    dT = (plus - minus) / (2 * h)  # (N, n, 4, 4)
    R = T[:, None, :3, :3]
    W = dT[..., :3, :3] @ np.swapaxes(R, -1, -2)  # Ṙ Rᵀ = ω̃
    omega = 0.5 * np.stack((W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]), -1)
    v = dT[..., :3, 3]
    J0 = np.swapaxes(np.concatenate((omega, v), axis=-1), -1, -2)  # (N, 6, n)
    Rt = np.swapaxes(T[:, :3, :3], -1, -2)
    Je = np.concatenate((Rt @ J0[:, :3], Rt @ J0[:, 3:]), axis=-2)
    return J0, Je


# -- the K-1207 report ------------------------------------------------------------------------------


_URDF_SOURCE = "generated by k1207.urdf_text() into a temporary file"


@contextmanager
def _k1207_urdf(zero_offset: bool) -> Iterator[Path]:
    """urdf_text() written to a temporary file (removed afterwards) for the consumers that read files.

    The library validates what it generates; that a checkout's committed urdf/ files equal it is a
    test of the repository (tests/test_urdf.py), not a runtime check.
    """
    name = "k1207_zero_offset" if zero_offset else "k1207"
    with tempfile.TemporaryDirectory(prefix="k1207-") as directory:
        path = Path(directory) / f"{name}.urdf"
        path.write_text(urdf_text(zero_offset), encoding="utf-8")
        yield path


@dataclass
class _K1207Context:
    arm: Any
    Q: Array
    zero_offset: bool
    chain: UrdfChain
    reference: dict[str, Array]
    masks: dict[str, Array]
    versions: dict[str, str]
    frames: tuple[str, ...] = tuple(f"link_{i}" for i in range(8))

    def run(self, against: str) -> _Run:
        return _Run(self.reference, self.masks, against)

    def elbow_checks(self, run: _Run, rows: Rows, frames: Array, J_points: Array | None = None, how: str = "") -> None:
        """ψ from the backend's S, E, W (eq. 6) and, given their point Jacobians (…, 3, 6, 7), J^ψ (eq. 20)."""
        _elbow_checks(run, rows, self.arm, frames[..., :3, 3][..., list(SEW), :], J_points, how)


def _elbow_checks(
    run: _Run,
    rows: Rows,
    arm: Any,
    points: Array,
    J_points: Array | None = None,
    how: str = "",
    columns: Sequence[int] | None = None,
) -> None:
    """ψ of ``arm.sew`` (eq. 6 for the conventional angle) from a backend's S, E, W points (N, 3, 3) and,
    given their point Jacobians (N, 3, 6, n) [ω; v], J^ψ (eq. 20), its columns reordered by ``columns``."""
    eq6, eq20 = ("eq. 6", "eq. 20") if arm.sew.name == "conventional" else (f"{arm.sew.name} ψ", "its J^ψ")
    geometry = sew_geometry(arm.sew, points[..., 0, :], points[..., 1, :], points[..., 2, :], arm.tolerances)
    run.add("psi", geometry.psi, rows, note=f"{eq6} on its S, E, W")
    if J_points is not None:
        J_psi = psi_jacobian(geometry, *(J_points[..., k, 3:, :] for k in range(3)))
        J_psi = J_psi if columns is None else J_psi[..., columns]
        run.add("J_psi", J_psi, rows, note=f"{eq20} on its S, E, W and {how}")


def _psi_eq3(frames: Array, vertical: Array) -> Array:
    """ψ by eq. 3, atan2(ŵᵀ(ℓ × p), ℓᵀp) with ℓ = (w × V̂) × w: independent of eq. 6 in k1207.elbow."""
    S, E, W = (frames[..., i, :3, 3] for i in SEW)
    w, e = W - S, E - S
    w_hat = w / np.linalg.norm(w, axis=-1, keepdims=True)
    p = e - w_hat * np.sum(w_hat * e, axis=-1, keepdims=True)
    ell = np.cross(np.cross(w, vertical), w)
    return np.arctan2(np.sum(w_hat * np.cross(ell, p), axis=-1), np.sum(ell * p, axis=-1))  # eq. 3


def _dh_iteration(ctx: _K1207Context) -> list[Check]:
    run, Q, zo = ctx.run("k1207.dh iteration"), ctx.Q, ctx.zero_offset
    rows = np.arange(len(Q))
    T = dh.link_transforms(Q, zo)
    run.add("0T_i", T, rows, note="eq. 1 (link_transforms)")
    run.add("0J_7", dh.reference_jacobian(Q, 7, 0, zo), rows, note="eq. 7 (reference_jacobian)")
    run.add("7J_7", dh.reference_jacobian(Q, 7, 7, zo), rows, note="eq. 7 (reference_jacobian)")
    run.add("psi", _psi_eq3(T, ctx.arm.vertical), rows, note="eq. 3 on its S, E, W (the reference uses eq. 6)")
    # point Jacobians of O_i fixed to link i: eq. 7 columns j ≤ i only (eqs. 17, 18)
    J_points = np.stack([dh.reference_jacobian(Q, i, 0, zo) for i in SEW], axis=1)
    for k, i in enumerate(SEW):
        J_points[:, k, :, i:] = 0.0
    geometry = _sew_geometry(T, ctx.arm.vertical, ctx.arm.tolerances)
    J_psi = _elbow.elbow_jacobian(geometry, *(J_points[:, k, 3:, :] for k in range(3)))
    run.add("J_psi", J_psi, rows, note="eq. 20 on its S, E, W and eqs. 17, 18")
    return run.checks


def _fast_kernels(ctx: _K1207Context) -> list[Check]:
    """The default backend of K1207: the compiled kernels of k1207.kernels (numba)."""
    from .robot import K1207

    try:
        arm = K1207(zero_offset=ctx.zero_offset, vertical=ctx.arm.vertical, tolerances=ctx.arm.tolerances)
    except ImportError as exc:  # numba missing
        raise BackendUnavailable(str(exc)) from exc
    if arm.backend != "fast":
        raise BackendUnavailable(f"K1207() evaluates with {arm.backend!r}, not the compiled kernels")
    run, Q, rows = ctx.run("k1207 fast kernels"), ctx.Q, np.arange(len(ctx.Q))
    run.add("0T_i", arm.link_transforms(Q), rows, note="link_transforms (eq. 1, compiled)")
    run.add("0J_7", arm.jacobian(Q, 7, 0), rows, note="jacobian(q, 7, 0) (eq. 7, compiled)")
    run.add("7J_7", arm.jacobian(Q, 7, 7), rows, note="jacobian(q, 7, 7) (eq. 7, compiled)")
    run.add("psi", arm.elbow_angle(Q), rows, note="elbow_angle (eq. 6, compiled)")
    run.add("J_psi", arm.elbow_jacobian(Q), rows, note="elbow_jacobian (eq. 20, compiled)")
    ctx.versions["numba"] = package_version("numba")
    return run.checks


def _urdf_consumer(name: str) -> Callable[[_K1207Context], list[Check]]:
    def backend(ctx: _K1207Context) -> list[Check]:
        consumer = open_consumer(name, ctx.chain)
        run, rows = ctx.run(name), np.arange(len(ctx.Q))
        pose, jac0, jac_local = consumer.routines
        frames = consumer.poses(ctx.Q, ctx.frames)
        run.add("0T_i", frames, rows, note="; ".join(filter(None, (pose, consumer.note))))
        J_points = _optional(consumer.jacobians, ctx.Q, [f"link_{i}" for i in SEW])
        if J_points is not None:
            run.add("0J_7", J_points[:, 2], rows, note=jac0)
        J77 = _optional(consumer.jacobians, ctx.Q, ["link_7"], local=True)
        if J77 is not None:
            run.add("7J_7", J77[:, 0], rows, note=jac_local)
        ctx.elbow_checks(run, rows, frames, J_points, jac0)
        ctx.versions[consumer.package] = consumer.version
        return run.checks

    return backend


def _optional(method: Callable[..., Array], *args: Any, **kwargs: Any) -> Array | None:
    try:
        return method(*args, **kwargs)
    except NotProvided:
        return None


def _rtb_dh(ctx: _K1207Context) -> list[Check]:
    """roboticstoolbox DHRobot of RevoluteMDH links with (α_{i-1}, a_{i-1}, d_i) from dh.dh_table."""
    rtb = import_backend("roboticstoolbox", "roboticstoolbox-python")
    robot = rtb.DHRobot([rtb.RevoluteMDH(alpha=a, a=length, d=d) for a, length, d in dh.dh_table(ctx.zero_offset)])
    run, Q, rows = ctx.run("roboticstoolbox DHRobot"), ctx.Q, np.arange(len(ctx.Q))
    frames = np.array([[T.A for T in robot.fkine_all(q)] for q in Q])
    run.add("0T_i", frames, rows, note="fkine_all; RevoluteMDH links from dh.dh_table")
    run.add("0J_7", omega_v(np.array([robot.jacob0(q) for q in Q])), rows, note="jacob0")
    run.add("7J_7", omega_v(np.array([robot.jacobe(q) for q in Q])), rows, note="jacobe")
    ctx.elbow_checks(run, rows, frames)
    ctx.versions["roboticstoolbox-python"] = package_version("roboticstoolbox-python")
    return run.checks


def _closed_form(ctx: _K1207Context) -> list[Check]:
    try:
        from . import closed_form
    except ImportError as exc:
        raise BackendUnavailable("k1207.closed_form not available") from exc
    run, Q, zo, rows = ctx.run("closed form (eqs. 11–16)"), ctx.Q, ctx.zero_offset, np.arange(len(ctx.Q))
    run.add("3J_3", closed_form.j33(Q, zo), rows, note="eq. 16" if zo else "eq. 12")
    run.add("0P_3", closed_form.p03(Q, zo), rows, note="eq. 14")
    run.add("0R_3", closed_form.r03(Q), rows, note="eq. 15")
    run.add("0J_0", closed_form.j00(Q, zo), rows, note="eq. 13")
    run.add("0J_7", closed_form.j07(Q, zo), rows, note="eq. 11")
    return run.checks


def _finite_differences(ctx: _K1207Context) -> list[Check]:
    h, Q, zo = FD_STEP, ctx.Q, ctx.zero_offset
    run, rows = ctx.run("central differences"), np.arange(len(Q))
    T = dh.link_transforms(Q, zo)
    plus, minus = _central_differences(lambda X: dh.link_transforms(X, zo), Q, h)
    J0, J7 = _fd_jacobians(T[:, 7], plus[:, :, 7], minus[:, :, 7], h)
    reach = 1.0 + float(np.abs(dh.dh_table(zo)[:, 1:]).sum())  # ≥ any lever arm, metres
    tol = fd_tolerance(h, reach, reach)
    run.add("0J_7", J0, rows, tol, note=f"h = {h:g} on the D-H iteration's 0T_7")
    run.add("7J_7", J7, rows, tol, note=f"h = {h:g} on the D-H iteration's 0T_7")
    args = (ctx.arm.vertical, ctx.arm.tolerances)
    dpsi = _wrapped(_sew_geometry(plus, *args).psi - _sew_geometry(minus, *args).psi) / (2 * h)
    # s = the largest |J^ψ| entry compared; measured: |ψ'''| ≲ 6 s³ (error ≈ s³h² at h = 1e-3), noise ≈ 16 ε s
    s = run.scale("J_psi", rows)
    run.add("J_psi", dpsi, rows, fd_tolerance(h, 6 * s**3, s), note=f"h = {h:g} on ψ (eq. 6) of the D-H iteration")
    return run.checks


K1207_BACKENDS: dict[str, Callable[[_K1207Context], list[Check]]] = {
    "k1207.dh iteration": _dh_iteration,
    "k1207 fast kernels": _fast_kernels,
    "yourdfpy": _urdf_consumer("yourdfpy"),
    "mujoco": _urdf_consumer("mujoco"),
    "roboticstoolbox (URDF)": _urdf_consumer("roboticstoolbox (URDF)"),
    "roboticstoolbox DHRobot": _rtb_dh,
    "closed form (eqs. 11–16)": _closed_form,
    "central differences": _finite_differences,
}


def _run_backends(
    report: ValidationReport, backends: dict[str, Callable[[Any], list[Check]]], ctx: Any
) -> ValidationReport:
    for name, backend in backends.items():
        try:
            report.checks.extend(backend(ctx))
        except BackendUnavailable as exc:
            report.skipped.append(Skipped(name, str(exc)))
    return report


def _rng_q(n: int, seed: int, chain: UrdfChain) -> Array:
    if n < 1:
        raise ValueError(f"the number of configurations must be at least 1, got {n}")
    return chain.sample(n, np.random.default_rng(seed))


def _psi_comparable(g: Any) -> Array:
    """Where ψ is well conditioned: rounding in eq. 20 is amplified by (1 + ‖e‖/‖w‖)/‖p‖ + 1/‖w × V̂‖
    (for the stereographic angle, ‖w‖ ‖ŵ − ê_t‖ in place of ‖w × V̂‖)."""
    w_norm = np.linalg.norm(g.w, axis=-1)
    margin = g.margin
    return (g.p_norm >= PSI_MARGIN) & (w_norm >= PSI_MIN_REACH) & (w_norm * margin >= PSI_MARGIN)


def _psi_note(arm: Any, count: int) -> str:
    conventional = arm.sew.name == "conventional"
    away, where = ("‖w × V̂‖", "vertical through S") if conventional else ("‖w‖ ‖ŵ − ê_t‖", "singular half-line")
    return (
        f"compared at the {count} configurations with ‖p‖ ≥ {PSI_MARGIN} m, ‖w‖ ≥ {PSI_MIN_REACH} m "
        f"and {away} ≥ {PSI_MARGIN} m (W that far from the {where})"
    )


def validate_k1207(n: int = 1000, seed: int = 1207, zero_offset: bool = False) -> ValidationReport:
    """Compare the K1207 Pinocchio model with every other route at n random configurations in [−π, π]^7.

    The reference is ``K1207(backend="pinocchio")``; the default compiled backend is one of the routes.
    """
    from .robot import K1207

    arm = K1207(zero_offset=zero_offset, backend=REFERENCE)
    if arm.backend != REFERENCE:
        raise RuntimeError(f"the reference arm must evaluate with {REFERENCE}, got backend {arm.backend!r}")
    arm_name = "zero-offset" if zero_offset else "offset"
    with _k1207_urdf(zero_offset) as path:
        chain = UrdfChain.read(path)
        Q = _rng_q(n, seed, chain)
        return _k1207_report(arm, chain, Q, seed, f"k1207 validate: K1207 ({arm_name} arm)", _URDF_SOURCE)


def _k1207_report(arm: Any, chain: UrdfChain, Q: Array, seed: int, subject: str, source: str) -> ValidationReport:
    n, zero_offset = len(Q), arm.zero_offset
    st = arm.state(Q)
    reference = {
        "0T_i": st.frames,
        "0J_7": st.jacobian0,
        "7J_7": arm.jacobian_of(st, 7, 7),
        "psi": st.elbow.psi,
        "J_psi": st.elbow_jacobian,
        "3J_3": arm.jacobian_of(st, 3, 3),
        "0J_0": arm.jacobian_of(st, 0, 0),
        "0P_3": st.frames[:, 3, :3, 3],
        "0R_3": st.frames[:, 3, :3, :3],
    }
    margin_ok = _psi_comparable(st.elbow)
    masks = {"psi": margin_ok, "J_psi": margin_ok}
    versions = {REFERENCE: package_version("pin"), "numpy": np.__version__}
    ctx = _K1207Context(arm, Q, zero_offset, chain, reference, masks, versions)
    report = ValidationReport(n, seed, subject, source, versions=versions, reference_arm=repr(arm))
    report.notes["0T_i"] = "the largest error over all of 0T_0 … 0T_7 (link_0 … link_7), rotation and translation"
    report.notes["psi, J_psi"] = _psi_note(arm, int(margin_ok.sum()))
    return _run_backends(report, K1207_BACKENDS, ctx)


# -- any URDF ---------------------------------------------------------------------------------------

URDF_CONSUMERS = ("yourdfpy", "mujoco", "roboticstoolbox (URDF)")


@dataclass
class _UrdfContext:
    chain: UrdfChain
    Q: Array
    frames: tuple[str, ...]
    ee: str
    reference: dict[str, Array]
    masks: dict[str, Array]
    versions: dict[str, str]
    notes: dict[str, str]
    arm: Any = None  # an SEWArm: then ψ and J^ψ too
    columns: list[int] = field(default_factory=list)  # the arm's joint k is the chain's joint columns[k]

    @property
    def sew_frames(self) -> list[str]:
        return [self.arm.shoulder, self.arm.elbow, self.arm.wrist] if self.arm is not None else []


def _consumer_checks(name: str, ctx: _UrdfContext) -> list[Check]:
    consumer = open_consumer(name, ctx.chain)
    run, Q, rows = _Run(ctx.reference, ctx.masks, name), ctx.Q, np.arange(len(ctx.Q))
    pose, jac0, jac_local = consumer.routines
    run.add("0T_f", consumer.poses(Q, ctx.frames), rows, note=pose)
    if consumer.note:
        ctx.notes[name] = consumer.note
    J = _optional(consumer.jacobians, Q, [ctx.ee, *ctx.sew_frames])
    if J is not None:
        run.add("0J_ee", J[:, 0], rows, note=jac0)
    J_local = _optional(consumer.jacobians, Q, [ctx.ee], local=True)
    if J_local is not None:
        run.add("eeJ_ee", J_local[:, 0], rows, note=jac_local)
    if ctx.arm is not None:
        points = consumer.poses(Q, ctx.sew_frames)[..., :3, 3]
        _elbow_checks(run, rows, ctx.arm, points, None if J is None else J[:, 1:], jac0, ctx.columns)
    ctx.versions[consumer.package] = consumer.version
    return run.checks


def _arm_columns(arm: Any, chain: UrdfChain) -> list[int]:
    """Column of the chain's q for each of the arm's joints (matched by name)."""
    names = list(arm.model.names[1:])
    if sorted(names) != sorted(chain.joints):
        raise ValueError(
            f"the arm's joints {names} are not the movable joints {list(chain.joints)} of {str(chain.path)!r} "
            "(lock the same joints)"
        )
    return [chain.joints.index(n) for n in names]


def validate_urdf(
    path: str | Path,
    n: int = 1000,
    seed: int = 1207,
    frames: Sequence[str] | None = None,
    end_effector: str | None = None,
    *,
    arm: Any = None,
    locked_joints: Sequence[str] = (),
    subject: str | None = None,
) -> ValidationReport:
    """Poses of ``frames`` (default: every link) and Jacobians at ``end_effector`` (default: the arm's,
    else the deepest leaf link) of any URDF, Pinocchio against yourdfpy, MuJoCo, roboticstoolbox and
    central differences; given ``arm`` (an :class:`~k1207.SEWArm` read from this URDF) also ψ and J^ψ
    from each consumer's S, E, W against the arm's.

    Joint values are uniform within the URDF's limits (±π for continuous joints); ``locked_joints``
    (the arm's, when given) stay at 0. Poses are relative to the root link ("0"); ^0J_ee is
    represented in the root frame, ^eeJ_ee in the end-effector frame.
    """
    locked = tuple(arm.locked_joints) if arm is not None else tuple(locked_joints)
    chain = UrdfChain.read(path, locked)
    frames = tuple(frames) if frames else chain.links
    ee = end_effector or (arm.end_effector if arm is not None else None) or chain.deepest_leaf()
    Q = _rng_q(n, seed, chain)
    pinocchio = open_consumer(REFERENCE, chain)
    versions = {REFERENCE: pinocchio.version, "numpy": np.__version__}
    report = ValidationReport(n, seed, subject or f"k1207 validate --urdf {path}", str(path), versions=versions)
    ctx = _UrdfContext(chain, Q, frames, ee, {}, {}, versions, report.notes, arm)
    chain.check_frames([*frames, ee, *ctx.sew_frames])
    ctx.reference.update(
        {
            "0T_f": pinocchio.poses(Q, frames),
            "0J_ee": pinocchio.jacobians(Q, [ee])[:, 0],
            "eeJ_ee": pinocchio.jacobians(Q, [ee], local=True)[:, 0],
        }
    )
    report.notes["frames"] = f"0 = root link {chain.root!r}; f ∈ {list(frames)}; ee = {ee!r}"
    report.notes["joints"] = ", ".join(chain.joints) + (f" (locked at 0: {', '.join(locked)})" if locked else "")
    if chain.crooked_axes():
        report.notes["axes"] = (
            f"joint axes not along ±x, ±y, ±z: {', '.join(chain.crooked_axes())}; roboticstoolbox-python's URDF "
            "reader is known to mishandle such joints (its upstream issue 253)"
        )
    if arm is not None:
        ctx.columns = _arm_columns(arm, chain)
        st = arm.state(Q[:, ctx.columns])
        ctx.reference.update({"psi": st.elbow.psi, "J_psi": st.elbow_jacobian})
        ctx.masks["psi"] = ctx.masks["J_psi"] = _psi_comparable(st.elbow)
        report.reference_arm = repr(arm)
        report.notes["psi, J_psi"] = _psi_note(arm, int(ctx.masks["psi"].sum())) + "; the reference is the arm's"
    for name in URDF_CONSUMERS:
        try:
            report.checks.extend(_consumer_checks(name, ctx))
        except BackendUnavailable as exc:
            report.skipped.append(Skipped(name, str(exc)))
    report.checks.extend(_urdf_differences(ctx, pinocchio))
    return report


def _urdf_differences(ctx: _UrdfContext, pinocchio: Any) -> list[Check]:
    """Central differences of Pinocchio's poses of ee (Jacobians) and of S, E, W (J^ψ, with the arm)."""
    h, Q, rows = FD_STEP, ctx.Q, np.arange(len(ctx.Q))
    plus, minus = _central_differences(lambda X: pinocchio.poses(X, [ctx.ee, *ctx.sew_frames]), Q, h)
    J0, Je = _fd_jacobians(pinocchio.poses(Q, [ctx.ee])[:, 0], plus[:, :, 0], minus[:, :, 0], h)
    reach = 1.0 + 2.0 * float(np.max(np.linalg.norm(pinocchio.poses(Q, ctx.chain.links)[..., :3, 3], axis=-1)))
    run = _Run(ctx.reference, ctx.masks, "central differences")
    for quantity, J in (("0J_ee", J0), ("eeJ_ee", Je)):
        run.add(quantity, J, rows, fd_tolerance(h, reach, reach), note=f"h = {h:g} on Pinocchio's pose of ee")
    if ctx.arm is not None:

        def psi(poses: Array) -> Array:
            S, E, W = (poses[..., k, :3, 3] for k in (1, 2, 3))
            return sew_geometry(ctx.arm.sew, S, E, W, ctx.arm.tolerances).psi

        dpsi = _wrapped(psi(plus) - psi(minus)) / (2 * h)
        s = run.scale("J_psi", rows)  # as for the K-1207: third derivative of ψ ≲ 6 s³, noise ≈ 16 ε s
        note = f"h = {h:g} on ψ of Pinocchio's S, E, W"
        run.add("J_psi", dpsi[:, ctx.columns], rows, fd_tolerance(h, 6 * s**3, s), note=note)
    return run.checks
