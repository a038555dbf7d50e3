"""The compiled entry points: single configurations (status return) and batches (GIL released).

Every kernel takes the arm as data: one vector, the chain (k1207.chain) followed by the SEW
parameters (k1207.sew), so a new
arm compiles nothing. Single-call kernels return :data:`OK`, :data:`BAD_Q` (q not 7 finite
numbers) or :data:`UNDEFINED` (ψ undefined) and let the Python caller raise; the batch kernel
writes NaN into ψ and J^ψ rows where ψ is undefined. A single call and a batch row run the same
inlined code, so they agree bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

from .._numba import inline, jit, jit_nogil
from ..chain import FRAME_ROW, HEADER, JOINT_ROW
from ..sew._formula import EVERYTHING, PSI, ROWS
from ..sew.base import G_DEFINED, G_PSI, G_SIZE
from ._chain import cos_sin_q, elbow_jacobian, frame_pose, jacobian, joint_frames, sew_geometry
from ._stack import stack_buffer
from ._trig import cos_sin_block

__all__ = [
    "AUGMENTED",
    "BAD_Q",
    "ELBOW",
    "ELBOW_JACOBIAN",
    "END_EFFECTOR",
    "FRAMES",
    "JACOBIAN",
    "OK",
    "UNDEFINED",
    "augmented1",
    "batch",
    "elbow_jacobian1",
    "fk1",
    "jacobian1",
    "links1",
    "pose",
    "psi1",
    "task_jacobian",
]

OK, BAD_Q, UNDEFINED = 0, 1, 2
FRAMES, END_EFFECTOR, JACOBIAN, ELBOW, ELBOW_JACOBIAN, AUGMENTED = 1, 2, 4, 8, 16, 32
_F, _G = 96, G_SIZE  # scratch: joint frames (8, 4, 3), geometry
_SCRATCH = _F + _G + 21  # + cos q, sin q, a contiguous copy of q
_BLOCK = 256  # batch rows whose cos/sin are computed together (a loop that vectorises)


@inline
def _scratch():  # type: ignore[no-untyped-def]
    W = numba.carray(stack_buffer(_SCRATCH), (_SCRATCH,))  # on the stack: no allocation per call
    return W[:_F].reshape((8, 4, 3)), W[_F : _F + _G], W[_F + _G :]  # F, G, CS (cos, sin, q)


@inline
def _sew_at(prm):  # type: ignore[no-untyped-def]
    """Where the SEW parameters start in a packed arm vector (chain, then SEW angle)."""
    return HEADER + 7 * JOINT_ROW + int(prm[0]) * FRAME_ROW


@inline
def _frames1(chain, q, F, CS):  # type: ignore[no-untyped-def]
    """Joint frames of one q (7,); False if q is not 7 finite numbers."""
    if not cos_sin_q(q, CS[14:21], CS[:7], CS[7:14]):
        return False
    joint_frames(chain, CS[:7], CS[7:14], F)
    return True


@inline
def pose(chain, q, T):  # type: ignore[no-untyped-def]
    """0T_ee (4, 4) into T for one q (7,); returns OK or BAD_Q."""
    F, _, CS = _scratch()
    if not _frames1(chain, q, F, CS):
        return BAD_Q
    frame_pose(chain, F, int(chain[0]) - 1, T)
    return OK


@inline
def task_jacobian(chain, sew, q, T, JA):  # type: ignore[no-untyped-def]
    """0T_ee into T (4, 4) and J^A = [^0J_ee; J^ψ] into JA (7, 7), rows [ω; v; ψ̇] at O_ee in the world.

    Returns (status, ψ): OK, BAD_Q or UNDEFINED (then ψ and row 6 are NaN).
    """
    F, G, CS = _scratch()
    if not _frames1(chain, q, F, CS):
        return BAD_Q, np.nan
    ee = int(chain[0]) - 1
    frame_pose(chain, F, ee, T)
    jacobian(chain, F, ee, -1, JA)
    psi, defined = sew_geometry(chain, sew, F, G, PSI | ROWS)
    elbow_jacobian(chain, F, G, JA[6])
    if not defined:
        return UNDEFINED, np.nan
    return OK, psi


@jit
def fk1(q, prm, out):  # type: ignore[no-untyped-def]
    chain = prm  # the SEW parameters after it are not needed
    return pose(chain, q, out)


@jit
def links1(q, prm, out):  # type: ignore[no-untyped-def]
    chain = prm  # the SEW parameters after it are not needed
    F, _, CS = _scratch()
    if not _frames1(chain, q, F, CS):
        return BAD_Q
    for k in range(out.shape[0]):
        frame_pose(chain, F, k, out[k])
    return OK


@jit
def jacobian1(q, prm, a, r, out):  # type: ignore[no-untyped-def]
    chain = prm  # the SEW parameters after it are not needed
    F, _, CS = _scratch()
    if not _frames1(chain, q, F, CS):
        return BAD_Q
    jacobian(chain, F, a, r, out)
    return OK


@jit
def psi1(q, prm):  # type: ignore[no-untyped-def]
    """ψ, or NaN for a bad q or an undefined ψ (the caller tells which)."""
    chain, sew = prm, prm[_sew_at(prm) :]
    F, G, CS = _scratch()
    if not _frames1(chain, q, F, CS):
        return np.nan
    psi, defined = sew_geometry(chain, sew, F, G, PSI)
    return psi if defined else np.nan


@jit
def elbow_jacobian1(q, prm, out):  # type: ignore[no-untyped-def]
    chain, sew = prm, prm[_sew_at(prm) :]
    F, G, CS = _scratch()
    if not _frames1(chain, q, F, CS):
        return BAD_Q
    _, defined = sew_geometry(chain, sew, F, G, ROWS)
    elbow_jacobian(chain, F, G, out)
    return OK if defined else UNDEFINED


@jit
def augmented1(q, prm, a, r, out):  # type: ignore[no-untyped-def]
    chain, sew = prm, prm[_sew_at(prm) :]
    F, G, CS = _scratch()
    if not _frames1(chain, q, F, CS):
        return BAD_Q
    jacobian(chain, F, a, r, out)
    _, defined = sew_geometry(chain, sew, F, G, ROWS)
    elbow_jacobian(chain, F, G, out[6])
    return OK if defined else UNDEFINED


@jit_nogil
def batch(Q, prm, a, r, what, frames, ee, jac, geom, jpsi):  # type: ignore[no-untyped-def]
    """Row n of each output requested by the bits of ``what`` for validated Q (N, 7); others may be empty.

    frames (N, L, 4, 4) link frames; ee (N, 4, 4); jac (N, 6 or 7, 7) = ^rJ_a [ω; v], with J^ψ
    as row 6 if AUGMENTED; geom (N, G_SIZE) (k1207.sew.base; ψ NaN where undefined); jpsi (N, 7).
    """
    chain, sew = prm, prm[_sew_at(prm) :]
    F, G, _ = _scratch()
    C, S = np.empty((_BLOCK, 7)), np.empty((_BLOCK, 7))
    n_ee = int(chain[0]) - 1
    rows = (what & (ELBOW_JACOBIAN | AUGMENTED)) != 0
    for start in range(0, Q.shape[0], _BLOCK):
        stop = min(Q.shape[0], start + _BLOCK)
        cos_sin_block(Q[start:stop].reshape(-1), C.reshape(-1), S.reshape(-1))
        for n in range(start, stop):
            joint_frames(chain, C[n - start], S[n - start], F)
            if what & FRAMES:
                for k in range(frames.shape[1]):
                    frame_pose(chain, F, k, frames[n, k])
            if what & END_EFFECTOR:
                frame_pose(chain, F, n_ee, ee[n])
            if what & (JACOBIAN | AUGMENTED):
                jacobian(chain, F, a, r, jac[n])
            if what & (ELBOW | ELBOW_JACOBIAN | AUGMENTED):
                if what & ELBOW:
                    Gn = geom[n]
                    sew_geometry(chain, sew, F, Gn, EVERYTHING)
                    if Gn[G_DEFINED] == 0.0:
                        Gn[G_PSI] = np.nan
                else:  # J^ψ only: no ψ, only the entries it reads
                    Gn = G
                    sew_geometry(chain, sew, F, Gn, ROWS)
                if rows:
                    elbow_jacobian(chain, F, Gn, jpsi[n] if what & ELBOW_JACOBIAN else jac[n, 6])
                    if what & ELBOW_JACOBIAN and what & AUGMENTED:
                        jac[n, 6, :] = jpsi[n]
