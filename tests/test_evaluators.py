"""The evaluators behind an arm: shared between threads, read-only inputs, the Pinocchio fallback."""

from __future__ import annotations

import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pinocchio as pin
import pytest

from k1207 import K1207, ElbowAngleUndefined, SEWArm

from .conftest import REPO

K1207_URDF = REPO / "urdf" / "k1207.urdf"
FRAMES = {"shoulder": "link_1", "elbow": "link_4", "wrist": "link_7", "end_effector": "link_7"}


def _arms() -> dict[str, SEWArm]:
    arms = {
        "compiled": K1207(),
        "pinocchio": K1207(backend="pinocchio"),
        "stereographic pinocchio": K1207(backend="pinocchio", sew="stereographic"),
        "from_urdf pinocchio": SEWArm.from_urdf(K1207_URDF, evaluator="pinocchio", **FRAMES),
        "from_urdf compiled": SEWArm.from_urdf(K1207_URDF, **FRAMES),
    }
    try:
        from k1207.arms import panda

        arms["panda"] = panda()
    except ModuleNotFoundError:  # the extra is missing outside CI; CI installs it (tests/test_arms.py says so)
        pass
    return arms


def _quantities(arm: SEWArm, q: np.ndarray) -> list[np.ndarray]:
    return [arm.fk(q), arm.augmented_jacobian(q), np.atleast_1d(arm.elbow_angle(q)), arm.jacobian(q, 3, 2)]


@pytest.mark.parametrize("name", list(_arms()))
def test_one_arm_shared_by_threads_gives_the_single_threaded_results(name):
    """Four threads hammer one arm with different q: every result equals the single-threaded one, bit for bit.

    (Before per-thread Pinocchio data, fk was off by up to 1.3 and J^A by 22 under four threads.)
    """
    arm = _arms()[name]
    rng = np.random.default_rng(11)
    qs = rng.uniform(-np.pi, np.pi, (400, 7)) * 0.8  # inside the Panda's limits is not needed for evaluation
    expected = [_quantities(arm, q) for q in qs]

    def work(k: int) -> bool:
        order = np.random.default_rng(k).permutation(len(qs))
        for _ in range(3):
            for i in order:
                got = _quantities(arm, qs[i])
                if not all(np.array_equal(a, b, equal_nan=True) for a, b in zip(got, expected[i], strict=True)):
                    return False
        return True

    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads between almost every bytecode: races show up at once
    try:
        with ThreadPoolExecutor(4) as pool:
            assert all(pool.map(work, range(4)))
    finally:
        sys.setswitchinterval(switch)


def test_batch_rows_equal_single_calls_also_when_split_over_the_cores():
    """A batch large enough to be split over threads (kernels.PARALLEL_MIN_ROWS) equals single calls bit for bit."""
    from k1207.kernels import PARALLEL_MIN_ROWS

    arm = K1207()
    Q = np.random.default_rng(12).uniform(-np.pi, np.pi, (2 * PARALLEL_MIN_ROWS + 3, 7))
    batch = arm.augmented_jacobian(Q)
    for n in range(0, len(Q), 61):
        single = (
            arm.augmented_jacobian(Q[n]) if np.isfinite(batch[n]).all() else np.full((7, 7), np.nan)
        )  # an undefined ψ raises for one q; the batch row is NaN there
        assert np.array_equal(batch[n], single, equal_nan=True) or not np.isfinite(batch[n, 6]).all()


@pytest.mark.parametrize("name", ["augmented_jacobian", "elbow_jacobian", "fk"])
@pytest.mark.parametrize("which", ["K-1207", "Panda"])
def test_large_batches_equal_single_calls(name, which):
    """Batches past kernels._structured.STREAM_MIN_ROWS (the K-1207's J^A: streaming stores into a
    fresh output populated while the other thread computes): sampled rows equal single calls bit
    for bit."""
    from k1207 import arms
    from k1207.kernels._structured import STREAM_MIN_ROWS

    arm = K1207() if which == "K-1207" else arms.panda()
    Q = np.random.default_rng(14).uniform(-np.pi, np.pi, (STREAM_MIN_ROWS + 7, 7))
    batch = getattr(arm, name)(Q)
    for n in range(0, len(Q), 997):
        try:
            single = getattr(arm, name)(Q[n])
        except ElbowAngleUndefined:
            continue
        assert np.array_equal(batch[n], single)


@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
@pytest.mark.parametrize("batch", [False, True], ids=["single", "batch"])
def test_read_only_inputs_are_accepted(backend, batch):
    """q with writeable=False or from np.frombuffer (once a raw numba TypeError) gives the same results."""
    arm = K1207(backend=backend)
    q = np.random.default_rng(13).uniform(-2, 2, (5, 7) if batch else 7)
    frozen = q.copy()
    frozen.flags.writeable = False
    buffered = np.frombuffer(q.tobytes()).reshape(q.shape)
    for name in ("fk", "link_transforms", "jacobian", "elbow_angle", "elbow_jacobian", "augmented_jacobian"):
        f = getattr(arm, name)
        want = f(q)
        assert np.array_equal(f(frozen), want) and np.array_equal(f(buffered), want), name
    assert np.array_equal(arm.margins(frozen)["p_norm"], arm.margins(q)["p_norm"])
    assert np.array_equal(arm.state(buffered).jacobian0, arm.state(q).jacobian0)
    if not batch:
        T, psi = arm.fk(q), arm.elbow_angle(q)
        rows = arm.self_motion(buffered, np.array([psi + 0.05]))
        assert rows.shape == (1, 7)
        assert np.abs(arm.fk(rows[0]) - T).max() <= 1e-12  # the self-motion promises its pose to 1e-12


@pytest.mark.parametrize("dtype", [np.float32, np.int64, ">f8"])
def test_other_dtypes_are_converted_not_reinterpreted(dtype):
    """numba's entry points would reinterpret any 8-byte dtype; the evaluator lets only float64 through."""
    arm = K1207()
    q = np.arange(7) if dtype is np.int64 else np.linspace(-1, 1, 7)
    assert np.array_equal(arm.fk(q.astype(dtype)), arm.fk(q.astype(dtype).astype(np.float64)))


def test_strided_q_is_read_with_its_strides():
    arm = K1207()
    Q = np.random.default_rng(14).uniform(-2, 2, (7, 7))
    column = Q[:, 2]  # a 1-D view with stride 56 bytes
    assert np.array_equal(arm.fk(column), arm.fk(column.copy()))
    assert np.array_equal(arm.augmented_jacobian(column), arm.augmented_jacobian(np.ascontiguousarray(column)))


def test_pinocchio_data_is_one_per_thread_and_the_arms_is_not_the_evaluators():
    """arm.data and the Pinocchio evaluator's data: the same Data again in one thread, another in each
    other thread, and the arm's never the one the evaluator computes in (evaluating would overwrite it)."""
    arm = K1207(backend="pinocchio")
    mine = (arm.data, arm.evaluator.data)
    assert arm.data is mine[0] and arm.evaluator.data is mine[1] and mine[0] is not mine[1]
    with ThreadPoolExecutor(1) as pool:
        theirs = pool.submit(lambda: (arm.data, arm.evaluator.data)).result()
    assert theirs[0] is not mine[0] and theirs[1] is not mine[1]
    q = np.full(7, 0.3)
    pin.forwardKinematics(arm.model, arm.data, q)
    before = arm.data.oMi[7].homogeneous.copy()
    arm.fk(-q)
    assert np.array_equal(arm.data.oMi[7].homogeneous, before)


@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
def test_augmented_jacobian_into_out_equals_the_fresh_result(backend):
    """out= receives exactly what a call without it returns (np.array_equal, NaN rows included),
    batch and single, also reused; a batch split over the cores equals single calls row by row."""
    from k1207.kernels import PARALLEL_MIN_ROWS

    arm = K1207(zero_offset=True, backend=backend)  # straight up at q = 0, where ψ is undefined
    n = 2 * PARALLEL_MIN_ROWS + 3 if backend == "fast" else 40
    Q = np.random.default_rng(21).uniform(-np.pi, np.pi, (n, 7))
    Q[1] = 0.0  # S, E, W on the vertical: ψ undefined, a NaN row
    fresh = arm.augmented_jacobian(Q)
    out = np.full((n, 7, 7), 7.0)
    assert arm.augmented_jacobian(Q, out=out) is out and np.array_equal(out, fresh, equal_nan=True)
    assert np.isnan(out[1, 6]).all()
    assert arm.augmented_jacobian(Q[::-1], out=out) is out  # reused for the next chunk
    assert np.array_equal(out, fresh[::-1], equal_nan=True)
    for k in range(2, n, 97):
        assert np.array_equal(out[n - 1 - k], arm.augmented_jacobian(Q[k]))
    one = np.empty((7, 7))
    assert arm.augmented_jacobian(Q[2], point=3, frame=2, out=one) is one
    assert np.array_equal(one, arm.augmented_jacobian(Q[2], point=3, frame=2))
    some = np.empty((5, 7, 7))
    arm.augmented_jacobian(Q[:5], "link_5", "link_1", out=some)
    assert np.array_equal(some, arm.augmented_jacobian(Q[:5], "link_5", "link_1"), equal_nan=True)


@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
def test_augmented_jacobian_out_is_checked(backend):
    """A wrong out= is a ValueError saying what is wrong (never a numba TypeError or a silent copy),
    and an undefined ψ still raises for a single q."""
    from k1207 import ElbowAngleUndefined

    arm = K1207(zero_offset=True, backend=backend)
    Q = np.random.default_rng(22).uniform(-np.pi, np.pi, (6, 7))
    frozen = np.empty((6, 7, 7))
    frozen.flags.writeable = False
    cases = {
        "shape": (np.empty((6, 6, 7)), "shape"),
        "single-shape": (np.empty((1, 7, 7)), "shape"),
        "dtype": (np.empty((6, 7, 7), np.float32), "dtype"),
        "byte order": (np.empty((6, 7, 7), ">f8"), "dtype"),
        "strided": (np.empty((6, 7, 14))[:, :, ::2], "C-contiguous"),
        "read-only": (frozen, "writeable"),
        "list": ([[0.0] * 7] * 7, "numpy array"),
    }
    for name, (out, message) in cases.items():
        q = Q[0] if name == "single-shape" else Q
        with pytest.raises(ValueError, match=message):
            arm.augmented_jacobian(q, out=out)
    buffer = np.zeros(6 * 49)
    with pytest.raises(ValueError, match="overlap"):
        arm.augmented_jacobian(buffer[:42].reshape(6, 7), out=buffer.reshape(6, 7, 7))
    with pytest.raises(ValueError, match="q must"):
        arm.augmented_jacobian(np.full(7, np.nan), out=np.empty((7, 7)))
    with pytest.raises(ElbowAngleUndefined):
        arm.augmented_jacobian(np.zeros(7), out=np.empty((7, 7)))


def test_single_calls_take_q_of_any_stride():
    """The kernels read a single q through its strides: strided and reversed views give the results
    of a contiguous copy bit for bit, and other dtypes still go through validation."""
    arm = K1207()
    q = np.random.default_rng(23).uniform(-np.pi, np.pi, 7)
    views = {
        "every other": np.repeat(q, 2)[::2],
        "a column": np.stack([q, -q], axis=1)[:, 0],
        "reversed": q[::-1].copy()[::-1],
    }
    for name in ("fk", "link_transforms", "jacobian", "elbow_angle", "elbow_jacobian", "augmented_jacobian"):
        f, want = getattr(arm, name), getattr(arm, name)(q.copy())
        for label, view in views.items():
            assert view.strides != (8,) and np.array_equal(f(view), want), (name, label)
    assert arm.elbow_angle(q.astype(np.float32)) == pytest.approx(arm.elbow_angle(q.astype(np.float32).astype(float)))
    assert arm.elbow_angle(np.round(q).astype(np.int64)) == arm.elbow_angle(np.round(q))


def test_a_subclass_override_is_not_bypassed():
    """SEWArm binds the evaluator's fk (and the other pass-through methods) on the instance, but not
    over a subclass's own method."""

    class Shifted(K1207):
        def fk(self, q):  # type: ignore[no-untyped-def]
            return super().fk(q) + 1.0

    q = np.full(7, 0.2)
    assert np.array_equal(Shifted().fk(q), K1207().fk(q) + 1.0)
    assert np.array_equal(Shifted().elbow_angle(q), K1207().elbow_angle(q))
