"""Every self-motion loop of a pose: :func:`self_motion_loops` and :class:`SelfMotionLoop`.

The self-motion of a pose T (configurations with 0T_ee = T) of a 7R arm is a set of closed curves
in the joint torus. :func:`self_motion_loops` finds all of them with a global method — a grid over
(q2, q6) with a closed-form inner solve (:mod:`._search`) that puts a point on every loop whose
projection crosses a grid line — and traces each whole by arc-length continuation
(:mod:`._trace`). docs/every-solution.md gives the derivation and how completeness is tested.
"""

from __future__ import annotations

import functools
import math
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..chain import FRAME_ROW, HEADER, JOINT_ROW
from ..exceptions import IncompleteSearch, ModelNotSupported
from ..ik.limits import JointLimits
from ..ik.native import compiled_data
from ..ik.task import rigid_transform
from ..sew import sew_geometry
from ..sew.base import CASES
from . import _trace, _walk
from ._search import grid_residuals

if TYPE_CHECKING:
    from ..arm import SEWArm

__all__ = [
    "GIVEN_LOOP_TOL",
    "GRID",
    "MAX_STEP",
    "LoopStack",
    "SelfMotionLoop",
    "box_fraction",
    "check_psi_defined",
    "grid_axes",
    "kernel_data",
    "limits_box",
    "loops_of",
    "pose_loops",
    "pose_stack",
    "self_motion_loops",
    "stack",
    "trace_loops",
    "trace_stack",
]

Array = NDArray[np.float64]

GRID = 64  # nodes per axis of the (q2, q6) grid: loops whose projection stays inside one 0.1 rad cell are missed
MAX_STEP = 0.1  # rad: largest arc-length step of a traced loop (rows are at most this far apart)
FOLD_PSI_TOL = 1e-9  # rad: a fold's ψ is bisected to within this of the extremum (far less in practice)
_CAPACITY = 40_000  # traced rows per pose (a K-1207 pose uses 400–1 500)
SAFETY_STARTS = 48  # configurations projected onto the pose after the grid (the safety net: docs/every-solution.md)
_STARTS = np.random.default_rng(1207).uniform(-np.pi, np.pi, (SAFETY_STARTS, 7))  # fixed: results are deterministic
BOX_SAFETY_STARTS = 8  # the fewest safety-net starts over a box (trace_loops)
_LOCAL = threading.local()  # per thread: the tracer's row buffers (reused; loops copy their rows out)


def _buffers() -> tuple[Array, Array, Array, Array, Array, NDArray[np.int64], NDArray[np.int64]]:
    """This thread's (P, PSI, G, TAN, S, starts, status) for :func:`_search_loops` (allocated once:
    fresh arrays of _CAPACITY rows cost page faults at every call)."""
    try:
        return _LOCAL.buffers  # type: ignore[no-any-return]
    except AttributeError:
        _LOCAL.buffers = (
            np.empty((_CAPACITY, 7)),
            np.empty(_CAPACITY),
            np.empty(_CAPACITY),
            np.empty((_CAPACITY, 7)),
            np.empty(_CAPACITY),
            np.empty(257, dtype=np.int64),
            np.empty(257, dtype=np.int64),
        )
        return _LOCAL.buffers  # type: ignore[no-any-return]


_STRUCTURE_TOL = 1e-9  # m: axes 1, 3 (and 5, 7) must meet to within this for the grid's closed forms


@dataclass(frozen=True)
class SelfMotionLoop:
    """One connected self-motion loop of a pose.

    ``q`` (K, 7): configurations along the closed loop by arc length ``s`` (K,) (joint-space metric,
    rad: the pseudo-arc length, each row's step along the previous row's tangent, within a few percent
    of the arc; ``q`` is continuous along the loop, so a joint that turns fully drifts by 2π), ``length``
    that of the whole loop; ``psi`` (K,) ψ along it; ``folds`` (F,) ψ at its folds (ψ
    extrema: det J^A = 0 with J^ee of full rank) and ``fold_q`` (F, 7) the configurations there;
    ``fold_s`` (F,) their arc lengths; ``winding`` how many times ψ turns around along the loop
    (signed, in the direction of ``q``); ``tangent`` (K, 7) the unit null vector of J^ee at each row.
    """

    q: Array
    psi: Array
    s: Array
    length: float
    folds: Array
    fold_q: Array
    winding: int
    fold_s: Array  # (F,) arc length of each fold along the loop
    tangent: Array

    def __len__(self) -> int:
        return len(self.q)

    def segment_length(self, k: int) -> float:
        """The step from row k to the next along row k's tangent: the next row lies on the plane
        t_k · (q − q_k) = this (the last row's segment closes the loop on the first row)."""
        return (float(self.s[k + 1]) if k + 1 < len(self.s) else self.length) - float(self.s[k])


def kernel_data(arm: SEWArm) -> tuple[Array, Array]:
    """(chain, sew) vectors of the arm for the compiled search; refuses arms it cannot take."""
    data = compiled_data(arm)
    if data is None:
        raise ModelNotSupported(
            "the global self-motion search needs the compiled kernels (7 revolute joints in one chain); "
            f"this arm evaluates through {arm.backend}"
        )
    _check_structure(arm, data[0])
    return data


def _check_structure(arm: SEWArm, chain: Array) -> None:
    """Axes 1, 3 must meet for every q2 and axes 5, 7 for every q6 (the grid's closed forms), and the
    end effector must hang on joint 7."""
    if getattr(arm, "_every_solution_checked", False):
        return
    from ._search import axis_gaps

    for q2, q6 in zip(np.linspace(-3.0, 3.0, 9) + 0.123, np.linspace(3.0, -3.0, 9) - 0.321, strict=True):
        gaps = axis_gaps(chain, q2, q6)
        for (a, b), gap in zip(((1, 3), (5, 7)), gaps, strict=True):
            if np.isfinite(gap) and gap > _STRUCTURE_TOL:
                raise ModelNotSupported(
                    f"the every-solution search needs axes {a} and {b} to meet for every q{a + 1}; they are "
                    f"{gap:.3g} m apart at q{a + 1} = {q2 if a == 1 else q6:.3f} (the K-1207, its zero-offset arm "
                    "and the Panda qualify)"
                )
    ee_parent = chain[HEADER + 7 * JOINT_ROW + (int(chain[0]) - 1) * FRAME_ROW]
    if int(ee_parent) != 7:
        raise ModelNotSupported(f"the every-solution search needs the end effector on joint 7, not {int(ee_parent)}")
    object.__setattr__(arm, "_every_solution_checked", True)


def _frame(chain: Array, f: int) -> tuple[int, Array]:
    """(parent joint, X_f (4, 4)) of chain frame f."""
    b = HEADER + 7 * JOINT_ROW + f * FRAME_ROW
    X = np.eye(4)
    X[:3, :3] = chain[b + 1 : b + 10].reshape(3, 3)
    X[:3, 3] = chain[b + 10 : b + 13]
    return int(chain[b]), X


def check_psi_defined(arm: SEWArm, chain: Array, Tt: Array) -> None:
    """Raise IncompleteSearch when ψ is undefined on the whole self-motion of Tt: S and W are fixed by
    the pose (W on the last link, S on axis 1) and lie where the convention has no ψ (W on the line
    through S along V̂ for the conventional angle, or W at S). The search traces loops by ψ."""
    fixed = _fixed_points(chain.tobytes())
    if fixed is None:
        return  # S or W moves during the self-motion: ψ's definedness varies along it
    S, w_ee = fixed
    W = Tt[:3, :3] @ w_ee + Tt[:3, 3]
    d = W - S
    a = (1.0, 0.0, 0.0) if abs(d[0]) < 0.9 * math.sqrt(float(d @ d)) else (0.0, 1.0, 0.0)
    E = S + np.array((d[1] * a[2] - d[2] * a[1], d[2] * a[0] - d[0] * a[2], d[0] * a[1] - d[1] * a[0]))  # d × a
    g = sew_geometry(arm.sew, S, E, W, arm.tolerances)
    if not bool(g.defined) and CASES[int(g.case)] == "margin":  # the convention's reference singularity
        raise IncompleteSearch(
            f"ψ is undefined on this whole self-motion (S = {np.round(S, 6).tolist()} and "
            f"W = {np.round(W, 6).tolist()} are fixed by the pose), so its loops cannot be traced by ψ"
        )


@functools.lru_cache(maxsize=64)
def _fixed_points(chain_bytes: bytes) -> tuple[Array, Array] | None:
    """(S in the world, W in the end-effector frame) when the pose fixes both (S at the base on axis 1,
    W on the last link), else None; from the chain vector's bytes."""
    chain = np.frombuffer(chain_bytes, dtype=np.float64)
    n_frames = int(chain[0])
    p_s, X_s = _frame(chain, int(chain[1]))
    p_w, X_w = _frame(chain, int(chain[3]))
    p_e, X_e = _frame(chain, n_frames - 1)
    if p_w != 7 or p_e != 7 or p_s > 1 or np.hypot(X_s[0, 3], X_s[1, 3]) > 1e-12:
        return None
    b = HEADER
    P1 = np.eye(4)
    P1[:3, :3] = chain[b : b + 9].reshape(3, 3)
    P1[:3, 3] = chain[b + 9 : b + 12]
    S, w_ee = (P1 @ X_s if p_s == 1 else X_s)[:3, 3].copy(), (np.linalg.inv(X_e) @ X_w)[:3, 3].copy()
    S.flags.writeable = w_ee.flags.writeable = False  # shared by every call (cached)
    return S, w_ee


class LoopStack(NamedTuple):
    """Loops stacked one after another for the compiled walks (:mod:`._walk`): rows ``P`` (N, 7), ``PSI``,
    ``TAN``, ``S``; loop i is rows ``first[i]`` … ``first[i + 1] − 1``, ``lengths[i]`` long, winding
    ``winding[i]``; its folds (arc length ``fold_s``, ψ ``fold_psi``, configuration ``fold_q``) are
    ``fold_first[i]`` … ``fold_first[i + 1] − 1``."""

    P: Array
    PSI: Array
    TAN: Array
    S: Array
    first: NDArray[np.int64]
    lengths: Array
    winding: NDArray[np.int64]
    fold_s: Array
    fold_psi: Array
    fold_q: Array
    fold_first: NDArray[np.int64]

    def __len__(self) -> int:
        """The number of loops."""
        return len(self.first) - 1


def stack(loops: Sequence[SelfMotionLoop]) -> LoopStack:
    """The loops as one :class:`LoopStack` (rows and folds concatenated, loop after loop). Raises
    ``ValueError`` for a loop whose folds are not in order along it (as the tracer gives them)."""
    for k, lp in enumerate(loops):
        if len(lp.fold_s) and not (
            np.all(np.diff(lp.fold_s) >= 0.0) and 0.0 <= lp.fold_s[0] and lp.fold_s[-1] <= lp.length
        ):
            raise ValueError(f"loops[{k}]'s folds are not in order along it (fold_s must rise from 0 to its length)")

    def offsets(sizes: list[int]) -> NDArray[np.int64]:
        return np.concatenate(([0], np.cumsum(sizes, dtype=np.int64))).astype(np.int64)

    def joined(parts: list[Array], width: int = 0) -> Array:
        if parts:
            return np.ascontiguousarray(np.concatenate(parts), dtype=np.float64)
        return np.empty((0, width) if width else 0)

    return LoopStack(
        joined([lp.q for lp in loops], 7),
        joined([lp.psi for lp in loops]),
        joined([lp.tangent for lp in loops], 7),
        joined([lp.s for lp in loops]),
        offsets([len(lp.q) for lp in loops]),
        np.array([lp.length for lp in loops], dtype=np.float64),
        np.array([lp.winding for lp in loops], dtype=np.int64),
        joined([lp.fold_s for lp in loops]),
        joined([lp.folds for lp in loops]),
        joined([lp.fold_q for lp in loops], 7),
        offsets([len(lp.folds) for lp in loops]),
    )


def loops_of(st: LoopStack) -> list[SelfMotionLoop]:
    """The stacked loops as :class:`SelfMotionLoop` (their arrays are views of the stack's)."""
    out = []
    for i in range(len(st)):
        a, b = int(st.first[i]), int(st.first[i + 1])
        f0, f1 = int(st.fold_first[i]), int(st.fold_first[i + 1])
        loop = SelfMotionLoop(
            q=st.P[a:b],
            psi=st.PSI[a:b],
            s=st.S[a:b],
            length=float(st.lengths[i]),
            folds=st.fold_psi[f0:f1],
            fold_q=st.fold_q[f0:f1],
            winding=int(st.winding[i]),
            fold_s=st.fold_s[f0:f1],
            tangent=st.TAN[a:b],
        )
        out.append(loop)
    return out


def self_motion_loops(arm: SEWArm, T: ArrayLike, grid: int = GRID, max_step: float = MAX_STEP) -> list[SelfMotionLoop]:
    """Every self-motion loop of the pose T (4, 4) of ``arm``: a list of :class:`SelfMotionLoop`.

    Empty when T is out of reach. Raises :class:`~k1207.exceptions.IncompleteSearch` when a loop
    cannot be traced whole (T at a singular pose, or ψ undefined somewhere on the loop), and
    :class:`~k1207.exceptions.ModelNotSupported` for an arm whose axes 1, 3 or 5, 7 do not meet.
    """
    return pose_loops(arm, rigid_transform(T), grid, max_step)


GIVEN_LOOP_TOL = 1e-9  # m, rad: a given loop's rows must lie on the pose to this (traced rows: ~1e-13)


def pose_loops(
    arm: SEWArm,
    Tt: Array,
    grid: int = GRID,
    max_step: float = MAX_STEP,
    loops: Sequence[SelfMotionLoop] | None = None,
    within_limits: bool = False,
    until_winding: bool = False,
) -> list[SelfMotionLoop]:
    """The loops of the pose Tt (a rigid transform): ``loops`` when given, checked to be of this pose
    (their first rows, by the arm's forward kinematics; an empty list is the answer for a pose out of
    reach), else traced (:func:`trace_loops`): every loop, or with ``within_limits`` every loop that
    passes through the box of q2's and q6's limits (:func:`limits_box`; all that configurations inside
    the limits need) and possibly some others near it; with ``until_winding`` the search may stop at the
    first loop along which ψ winds (enough to tell the ψ reachable on an arm whose joints all turn fully)."""
    if loops is None:
        return loops_of(pose_stack(arm, Tt, grid, max_step, None, within_limits, until_winding))
    _check_search(grid, max_step)
    return _given(arm, Tt, loops)


def pose_stack(
    arm: SEWArm,
    Tt: Array,
    grid: int = GRID,
    max_step: float = MAX_STEP,
    loops: Sequence[SelfMotionLoop] | None = None,
    within_limits: bool = False,
    until_winding: bool = False,
) -> LoopStack:
    """:func:`pose_loops` stacked (:class:`LoopStack`), for the compiled walks: a search's loops are
    stacked as traced, without a :class:`SelfMotionLoop` each."""
    _check_search(grid, max_step)
    if loops is not None:
        return stack(_given(arm, Tt, loops))
    chain, sew = kernel_data(arm)
    check_psi_defined(arm, chain, Tt)
    box = limits_box(arm) if within_limits else None
    return trace_stack(chain, sew, Tt, int(grid), float(max_step), box=box, until_winding=until_winding)


def _check_search(grid: int, max_step: float) -> None:
    if not (isinstance(grid, (int, np.integer)) and 8 <= grid <= 1024):
        raise ValueError(f"grid must be an integer in [8, 1024], got {grid!r}")
    if not (isinstance(max_step, (int, float)) and 1e-3 <= max_step <= 0.5):
        raise ValueError(f"max_step must be in [0.001, 0.5] rad, got {max_step!r}")


def _given(arm: SEWArm, Tt: Array, loops: Sequence[SelfMotionLoop]) -> list[SelfMotionLoop]:
    """``loops`` as a list, checked to be :class:`SelfMotionLoop` of the pose Tt (their first rows)."""
    try:
        given = list(loops)  # traced for this pose (checked below), so its ψ and structure checks were passed then
    except TypeError:
        raise ValueError(f"loops must be the list of arm.self_motion_loops(T), got a {type(loops).__name__}") from None
    for k, loop in enumerate(given):
        if not isinstance(loop, SelfMotionLoop):
            raise ValueError(
                f"loops[{k}] is a {type(loop).__name__}, expected a SelfMotionLoop of arm.self_motion_loops(T)"
            )
    if not given:
        return given
    T = np.asarray(arm.fk(np.array([loop.q[0] for loop in given]))).reshape(-1, 4, 4)
    pos = np.linalg.norm(T[:, :3, 3] - Tt[:3, 3], axis=1)
    ori = np.linalg.norm(T[:, :3, :3] - Tt[:3, :3], axis=(1, 2))  # ≥ √2·sin(angle): enough to tell poses apart
    off = np.flatnonzero(~(np.maximum(pos, ori) <= GIVEN_LOOP_TOL))
    if len(off):
        k = int(off[0])
        raise ValueError(
            f"loops[{k}] is not a loop of this pose: its first row is {pos[k]:.3g} m and {ori[k]:.3g} (‖ΔR‖_F) "
            "from T; pass the loops of arm.self_motion_loops(T) for the same T"
        )
    return given


def limits_box(arm: SEWArm) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
    """(q2's, q6's) limits (lower, upper), each None when the joint turns fully (or is unlimited)."""
    limits = JointLimits.of(arm)
    q2, q6 = ((float(limits.lower[j]), float(limits.upper[j])) if limits.clamp[j] else None for j in (1, 5))
    return q2, q6


@functools.lru_cache(maxsize=256)
def _axis(n_grid: int, arc: tuple[float, float] | None) -> tuple[tuple[float, float, float], int]:
    """((first node, spacing, periodic), nodes) of one grid axis: the torus grid's, or over an arc."""
    h_torus = 2 * np.pi / n_grid
    if arc is None or arc[1] - arc[0] + 2 * h_torus >= 2 * np.pi:
        return (-np.pi + 0.5 * h_torus, h_torus, 1.0), n_grid
    lo, hi = arc
    if hi - lo < 0.25 * h_torus:  # a narrow (or zero) range: searched over a quarter cell about it
        lo, hi = 0.5 * (lo + hi) - 0.125 * h_torus, 0.5 * (lo + hi) + 0.125 * h_torus
    cells = max(1, int(np.ceil((hi - lo) / h_torus)))
    h = (hi - lo) / cells  # no coarser than the torus grid, with nodes on both ends of the arc …
    for shift in (0.0, 0.25, 0.5, 0.75):  # … unless one falls near 0 or π (axes 1, 3 or 5, 7 may be parallel)
        first = lo - (1.0 + shift) * h  # a cell beyond each end, so that every node of the arc has two neighbours
        n = cells + 3 + (1 if shift else 0)
        x = first + h * np.arange(n)
        if np.min(np.abs(np.remainder(x + 0.5 * np.pi, np.pi) - 0.5 * np.pi)) >= 0.1 * h:
            break
    return (first, h, 0.0), n + 1  # and the pad (grid_residuals)


def box_fraction(box: tuple[tuple[float, float] | None, tuple[float, float] | None] | None, grid: int = GRID) -> float:
    """The part of the (q2, q6) torus that the search grid over ``box`` (:func:`limits_box`) covers:
    the product of its arcs' lengths / 2π, over the axes the grid does not take whole."""
    fraction = 1.0
    for arc in box or ():
        if arc is not None and _axis(grid, arc)[0][2] == 0.0:
            fraction *= (arc[1] - arc[0]) / (2 * np.pi)
    return fraction


def grid_axes(
    n_grid: int, box: tuple[tuple[float, float] | None, tuple[float, float] | None] | None = None
) -> tuple[Array, int, int]:
    """(gx (6,), n2, n6) of the search grid (:func:`~._search.grid_residuals`): the n_grid × n_grid torus,
    or over the arcs of ``box`` (q2's, q6's (lower, upper), None for a full turn) with no coarser spacing."""
    (a2, n2), (a6, n6) = (_axis(n_grid, None if box is None else box[k]) for k in range(2))
    return np.array((*a2, *a6), dtype=np.float64), n2, n6


_SIDE: list[ThreadPoolExecutor] = []  # one worker for the search's independent half (_search_loops)
os.register_at_fork(after_in_child=_SIDE.clear)  # a forked child has no worker thread: it starts its own


def _side() -> ThreadPoolExecutor | None:
    """The search's second thread, for a call from the main thread (a call from another thread, such as
    the maps' and batches' pools, already shares the cores with its siblings and runs alone)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    if not _SIDE:
        _SIDE.append(ThreadPoolExecutor(max_workers=1, thread_name_prefix="k1207-search"))
    return _SIDE[0]


def _start(side: ThreadPoolExecutor | None, fn: Callable[..., Any], *args: Any) -> Future[Any] | None:
    """fn(*args) on the side thread, or None when there is none (or the interpreter is shutting down)."""
    if side is None:
        return None
    try:
        return side.submit(fn, *args)
    except RuntimeError:  # "cannot schedule new futures after interpreter shutdown"
        return None


def _search_loops(chain, sew, Tt, gx, n2, n6, grid, max_step, nets, P, PSI, G, TAN, S, starts, status, until_winding):  # type: ignore[no-untyped-def]
    """The compiled search (:mod:`._trace`) into the tracer's buffers; returns its loop count (−1: full).

    The grid's two halves of rows are computed at once, and the seeds that need no traced loop (dips,
    domain edges, islands, safety net: :func:`~._trace.side_seeds`) are found while the loops through
    the grid's sign changes are traced, on a second thread when :func:`_side` gives one (the
    compiled calls release the GIL); the seeds are taken in the same order either way, so the loops
    are the same bit for bit. With ``until_winding`` the search stops at the first loop through a sign
    change along which ψ winds (:func:`~._trace.grid_loops`), and finds the other seeds only when none
    does (the side thread would otherwise be left busy with seeds no one takes).
    """
    E, D = np.empty((n2, n6, 4)), np.empty((n2, n6, 3))
    side = _side()
    half = n2 // 2
    other = _start(side, grid_residuals, chain, Tt, gx, E, D, half, n2)
    grid_residuals(chain, Tt, gx, E, D, 0, n2 if other is None else half)
    if other is not None:
        other.result()
    seeds = None if until_winding else _start(side, _trace.side_seeds, chain, sew, Tt, gx, E, D, nets)
    head, nxt = np.full(grid * grid, -1, dtype=np.int64), np.full(P.shape[0], -1, dtype=np.int64)
    buffers = (P, PSI, G, TAN, S, starts, status, head, nxt)
    loops, rows, wound = _trace.grid_loops(chain, sew, Tt, gx, grid, max_step, E, *buffers, until_winding)
    if wound or loops < 0:
        return int(loops)
    Q, n_seeds = _trace.side_seeds(chain, sew, Tt, gx, E, D, nets) if seeds is None else seeds.result()
    loops, rows = _trace.add_seeds(chain, sew, Tt, grid, max_step, Q, n_seeds, *buffers, loops, rows)
    return int(loops)


def trace_loops(
    chain: Array,
    sew: Array,
    Tt: Array,
    grid: int,
    max_step: float,
    safety_starts: Array = _STARTS,
    box: tuple[tuple[float, float] | None, tuple[float, float] | None] | None = None,
    until_winding: bool = False,
) -> list[SelfMotionLoop]:
    """Every loop of the pose Tt (a rigid transform) from the kernel vectors of an arm (:func:`trace_stack`)."""
    return loops_of(trace_stack(chain, sew, Tt, grid, max_step, safety_starts, box, until_winding))


def trace_stack(
    chain: Array,
    sew: Array,
    Tt: Array,
    grid: int,
    max_step: float,
    safety_starts: Array = _STARTS,
    box: tuple[tuple[float, float] | None, tuple[float, float] | None] | None = None,
    until_winding: bool = False,
) -> LoopStack:
    """Every loop of the pose Tt (a rigid transform) from the kernel vectors of an arm, stacked; with ``box``
    (:func:`limits_box`), every loop through it; with ``until_winding``, only the loops up to the first
    through a sign change of the grid along which ψ winds, when one does (:func:`_search_loops`).

    ``safety_starts`` (S, 7): the safety net's configurations (tests pass none to check the grid's
    own seeds). Over a box they are spread over its arcs of q2, q6, and the first of them are used,
    as many as keep the torus net's density in (q2, q6) (at least :data:`BOX_SAFETY_STARTS`)."""
    P, PSI, G, TAN, S, starts, status = _buffers()
    gx, n2, n6 = grid_axes(grid, box)
    nets = np.array(safety_starts, dtype=np.float64, order="C", ndmin=2)
    for j, axis in ((1, 0), (5, 1)):
        if gx[3 * axis + 2] == 0.0 and box is not None and (arc := box[axis]) is not None:
            # over an arc, the net's starts spread over it (the search keeps only what is found there)
            nets[:, j] = arc[0] + np.remainder(nets[:, j] + np.pi, 2 * np.pi) / (2 * np.pi) * (arc[1] - arc[0])
    fraction = box_fraction(box, grid)
    if fraction < 1.0:
        nets = nets[: max(min(BOX_SAFETY_STARTS, len(nets)), int(np.ceil(fraction * len(nets))))].copy()
    n_loops = _search_loops(
        chain, sew, Tt, gx, n2, n6, grid, max_step, nets, P, PSI, G, TAN, S, starts, status, until_winding
    )
    if n_loops < 0:
        raise IncompleteSearch(f"this pose's loops need more than {_CAPACITY} rows or 256 loops")
    if status[-1] > 0:
        raise IncompleteSearch(
            "ψ is undefined at points of this pose's self-motion (W on the line through S along V̂, or E "
            "on the line SW), so its loops cannot be traced by ψ"
        )
    for k in range(n_loops):
        if status[k] != _trace.CLOSED:
            why = {_trace.CAP: "too long", _trace.STUCK: "a singular pose", _trace.BAD_START: "ψ undefined"}
            raise IncompleteSearch(
                f"self-motion loop {k} of this pose could not be traced whole ({why.get(int(status[k]), '?')}, "
                f"after {starts[k + 1] - starts[k]} rows from q = {np.round(P[starts[k]], 4).tolist()})"
            )
    if n_loops == 0:
        return stack([])
    # the loops' rows lie one after another in the buffers: what is per row is computed for all at once
    bounds = starts[: n_loops + 1].copy()
    first, ends = bounds[:-1], bounds[1:]
    # the closing segment ends where the first row lies along the last row's tangent: on that plane the
    # corrector's point at the segment's end is the first row (as every other segment's is the next row)
    closing = np.remainder(P[first] - P[ends - 1] + np.pi, 2 * np.pi) - np.pi
    lengths = S[ends - 1] + np.einsum("ij,ij->i", TAN[ends - 1], closing)
    n_rows = int(ends[-1])
    fold_psi, fold_s, fold_q = np.empty(n_rows), np.empty(n_rows), np.empty((n_rows, 7))
    fold_first = np.empty(n_loops + 1, dtype=np.int64)
    _walk.folds(chain, sew, Tt, P, G, TAN, S, bounds, lengths, fold_psi, fold_q, fold_s, fold_first)
    windings = np.array([_trace.winding(PSI, int(a), int(b)) for a, b in zip(first, ends, strict=True)])
    n_folds = int(fold_first[-1])
    return LoopStack(
        P=P[:n_rows].copy(),
        PSI=PSI[:n_rows].copy(),
        TAN=TAN[:n_rows].copy(),
        S=S[:n_rows].copy(),
        first=bounds,
        lengths=lengths,
        winding=windings.astype(np.int64),
        fold_s=fold_s[:n_folds],
        fold_psi=fold_psi[:n_folds],
        fold_q=fold_q[:n_folds],
        fold_first=fold_first,
    )
