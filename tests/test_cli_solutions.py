"""``k1207 ik --all``, ``k1207 psi-range`` and the every-loop plot of ``k1207 self-motion --plot``.

Outputs are checked against the library's ``arm.ik_all`` / ``arm.psi_intervals`` /
``arm.self_motion_loops`` called here, against Pinocchio's forward kinematics, and the plot by its
matplotlib objects (no image comparison).
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pinocchio as pin
import pytest

from k1207 import K1207, SEWArm
from k1207.cli import main
from k1207.solutions.loops import MAX_STEP
from tests.test_solutions import _k1207_limited

pytest.importorskip("matplotlib")

# a K-1207 configuration whose pose has 8 loops, three of them with two folds (found with
# np.random.default_rng(13); viz/self_motion.png is drawn at the same q)
FOLD_Q = "-2.133,0.374,-0.384,-3.131,-0.51,-0.629,2.912"
XYZ, RPY, PSI = "0.5,0,0.3", "0,1.2,0", 0.5
ROUNDING = 5e-10  # the text table prints 9 decimals: half a unit of the last digit, with margin
# m, rad: Pinocchio's FK of a printed row against T: 7 joints each rounded by ≤ ROUNDING, times a
# lever of at most 2 m (the arm's reach is below that; rad/rad for the orientation and ψ)
PRINTED_TOL = 7 * ROUNDING * 2


def _pose(xyz: str, rpy: str) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(*map(float, rpy.split(",")))  # Pinocchio's RPY: an independent conversion
    T[:3, 3] = [float(v) for v in xyz.split(",")]
    return T


def _pin_pose(arm: SEWArm, q: np.ndarray) -> np.ndarray:
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, q)
    return data.oMf[arm._ee_id].homogeneous


def _rows(out: str) -> np.ndarray:
    rows = [ln.split() for ln in out.splitlines() if re.match(r"^\s*\d+\s+[+-]\d+\.\d{9}\s", ln)]
    return np.array([[float(v) for v in r[1:]] for r in rows]).reshape(-1, 8)


def _usage_error(argv: list[str], capsys) -> str:
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"usage: k1207 {argv[0]}" in err, err
    return err


# -- ik --all -----------------------------------------------------------------------------------------


def test_ik_all_text_lists_every_configuration_with_its_residual(capsys):
    assert main(["ik", "--xyz", XYZ, "--rpy", RPY, "--psi", str(PSI), "--all"]) == 0
    out = capsys.readouterr().out
    arm = K1207()
    T = _pose(XYZ, RPY)
    expected = arm.ik_all(T, PSI)
    assert len(expected) > 0
    assert f"{len(expected)} configurations inside the joint limits" in out
    rows = _rows(out)
    assert rows.shape == (len(expected), 8)
    np.testing.assert_allclose(rows[:, :7], expected, rtol=0, atol=ROUNDING)
    for q, residual in zip(rows[:, :7], rows[:, 7], strict=True):
        assert np.max(np.abs(_pin_pose(arm, q) - T)) <= PRINTED_TOL
        assert abs(math.remainder(arm.elbow_angle(q) - PSI, 2 * math.pi)) <= PRINTED_TOL
        assert 0 <= residual <= 1e-12  # the default --tol; the printed 3 digits cannot exceed it


def test_ik_all_json_and_degrees(capsys):
    argv = ["ik", "--xyz", XYZ, "--rpy", RPY, "--psi", str(PSI), "--all"]
    assert main([*argv, "--json", "--tol", "1e-10"]) == 0
    data = json.loads(capsys.readouterr().out)
    arm = K1207()
    T = _pose(XYZ, RPY)
    Q = np.array(data["q"])
    # 1e-12 rad: JSON keeps every digit, but T here comes from Pinocchio's RPY, which rounds differently
    # from the CLI's (≤ 1e-16 apart): the polished solutions move by far less than the residual bound
    np.testing.assert_allclose(Q, arm.ik_all(T, PSI, tol=1e-10), rtol=0, atol=1e-12)
    assert data["count"] == len(Q) and data["tol"] == 1e-10 and data["psi"] == PSI
    for q, r, p, o, s in zip(
        Q, data["residual"], data["position_residual"], data["orientation_residual"], data["psi_residual"], strict=True
    ):
        assert r == max(p, o, s) <= 1e-10
        assert np.max(np.abs(_pin_pose(arm, q)[:3, 3] - T[:3, 3])) <= 1e-10
    expected = arm.ik_all(T, math.radians(PSI))  # with --deg, --psi 0.5 is in degrees
    matrix = ",".join(f"{v:.17g}" for v in T.reshape(-1))  # --T: --deg would make --rpy degrees too
    assert main(["ik", "--T", matrix, "--psi", str(PSI), "--all", "--deg"]) == (0 if len(expected) else 1)
    out = capsys.readouterr().out
    assert "every configuration for psi = +0.008726646 rad (+0.5000°)" in out
    assert len(expected) > 0  # this pose has solutions at ψ = 0.5° too: the degree table is checked
    block = out.split("q1 … q7 in deg")[1]
    degrees = np.array([[float(v) for v in ln.split()[1:]] for ln in block.strip().splitlines()])
    np.testing.assert_allclose(degrees, np.rad2deg(expected), rtol=0, atol=5e-7)  # 6 decimals printed


def test_ik_all_out_of_reach_says_so_and_exits_1(capsys):
    argv = ["ik", "--xyz", "5,0,0", "--rpy", "0,0,0", "--psi", "0", "--all"]
    assert main(argv) == 1
    assert "no configuration inside the joint limits" in capsys.readouterr().out
    assert main([*argv, "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["count"] == 0 and data["q"] == []


def test_ik_all_respects_urdf_joint_limits(tmp_path, capsys):
    arm = _k1207_limited(tmp_path)
    q = np.array([0.3, -0.6, 0.4, -1.2, -0.5, 0.7, 0.2])  # inside the limited URDF's limits
    T = arm.fk(q)
    psi = arm.elbow_angle(q)
    flags = ["--urdf", str(tmp_path / "k1207_limited.urdf"), "--shoulder", "link_1", "--elbow", "link_4"]
    flags += ["--wrist", "link_7", "--end-effector", "link_7"]
    matrix = ",".join(f"{v:.17g}" for v in T.reshape(-1))
    assert main(["ik", "--T", matrix, "--psi", repr(psi), "--all", "--json", *flags]) == 0
    Q = np.array(json.loads(capsys.readouterr().out)["q"])
    np.testing.assert_array_equal(Q, arm.ik_all(T, psi))
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    assert np.all((Q >= lo) & (Q <= hi))
    assert np.min(np.linalg.norm(np.remainder(Q - q + np.pi, 2 * np.pi) - np.pi, axis=1)) <= 1e-9  # q itself


@pytest.mark.parametrize(
    ("extra", "message"),
    [(["--q0", "0,0,0,0,0,0,0"], "--q0 is an initial guess"), (["--tol", "0.5"], "--tol with --all must be below")],
)
def test_ik_all_bad_input_is_a_usage_error(extra, message, capsys):
    err = _usage_error(["ik", "--xyz", XYZ, "--rpy", RPY, "--psi", "0.5", "--all", *extra], capsys)
    assert message in err


# -- psi-range ----------------------------------------------------------------------------------------


def test_psi_range_json_of_q_and_of_T_agree_with_the_library(tmp_path, capsys):
    arm = _k1207_limited(tmp_path)
    flags = ["--urdf", str(tmp_path / "k1207_limited.urdf"), "--shoulder", "link_1", "--elbow", "link_4"]
    flags += ["--wrist", "link_7", "--end-effector", "link_7"]
    q = np.array([0.3, -0.6, 0.4, -1.2, -0.5, 0.7, 0.2])
    T = _pin_pose(arm, q)
    expected = arm.psi_intervals(T)
    assert 0 < len(expected)
    fraction = sum(hi - lo for lo, hi in expected) / (2 * math.pi)
    assert fraction < 1  # the URDF's limits cut ψ: the check is not the trivial full circle
    assert main(["psi-range", "--q", ",".join(f"{v:.17g}" for v in q), "--json", *flags]) == 0
    by_q = json.loads(capsys.readouterr().out)
    matrix = ",".join(f"{v:.17g}" for v in T.reshape(-1))
    assert main(["psi-range", "--T", matrix, "--json", *flags]) == 0
    by_T = json.loads(capsys.readouterr().out)
    for data in (by_q, by_T):
        # 1e-9 rad: the library's stated accuracy of an interval end (Pinocchio's T vs the arm's FK differ ~1e-16)
        np.testing.assert_allclose(np.array(data["intervals"]), np.array(expected), rtol=0, atol=1e-9)
        assert data["fraction"] == pytest.approx(fraction, abs=1e-9)
    psi = arm.elbow_angle(q)
    assert any(lo <= psi <= hi for lo, hi in by_q["intervals"])  # q itself is feasible


def test_psi_range_text_in_radians_and_degrees(capsys):
    assert main(["psi-range", "--xyz", XYZ, "--rpy", RPY]) == 0
    out = capsys.readouterr().out
    expected = K1207().psi_intervals(_pose(XYZ, RPY))
    rows = [ln.split() for ln in out.splitlines() if re.match(r"^\s*[+-]\d+\.\d{9}\s", ln)]
    assert len(rows) == len(expected) > 0
    for (lo, hi, lo_deg, hi_deg), (elo, ehi) in zip(rows, expected, strict=True):
        assert float(lo) == pytest.approx(elo, abs=ROUNDING) and float(hi) == pytest.approx(ehi, abs=ROUNDING)
        assert float(lo_deg) == pytest.approx(math.degrees(elo), abs=1e-5)
        assert float(hi_deg) == pytest.approx(math.degrees(ehi), abs=1e-5)
    share = sum(hi - lo for lo, hi in expected) / (2 * math.pi)
    assert f"{100 * share:.2f}% of the circle" in out


def test_psi_range_out_of_reach_exits_1(capsys):
    assert main(["psi-range", "--xyz", "5,0,0", "--rpy", "0,0,0", "--json"]) == 1
    assert json.loads(capsys.readouterr().out) == {"arm": repr(K1207()), "intervals": [], "fraction": 0.0}
    assert main(["psi-range", "--xyz", "5,0,0", "--rpy", "0,0,0"]) == 1
    assert "no feasible psi" in capsys.readouterr().out


def test_psi_range_bad_input(capsys, tmp_path):
    err = _usage_error(["psi-range", "--q", FOLD_Q, "--xyz", XYZ, "--rpy", RPY], capsys)
    assert "not both" in err
    err = _usage_error(["psi-range", "--xyz", XYZ], capsys)
    assert "--rpy" in err
    from tests.test_kernels import _random_chain_urdf

    path = tmp_path / "random.urdf"
    path.write_text(_random_chain_urdf(np.random.default_rng(2)))
    flags = ["--urdf", str(path), "--shoulder", "l1", "--elbow", "l4", "--wrist", "l7", "--end-effector", "l7"]
    assert main(["psi-range", *flags]) == 2
    assert "axes 1 and 3" in capsys.readouterr().err


# -- self-motion --plot: every loop --------------------------------------------------------------------


def _wrapped_deg(a):
    return np.rad2deg(np.remainder(np.asarray(a) + np.pi, 2 * np.pi) - np.pi)


@pytest.fixture
def drawn(monkeypatch):
    """The figures the command draws (plot_self_motion_loops wrapped)."""
    import k1207.plot as plot

    figures = []
    original = plot.plot_self_motion_loops

    def spy(*args, **kwargs):
        fig = original(*args, **kwargs)
        figures.append((fig, args, kwargs))
        return fig

    monkeypatch.setattr(plot, "plot_self_motion_loops", spy)
    return figures


def test_self_motion_plot_draws_every_loop_and_marks_every_fold(tmp_path, capsys, drawn):
    png = tmp_path / "loops.png"
    assert main(["self-motion", "--q", FOLD_Q, "--n", "9", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    arm = K1207()
    q = np.array([float(v) for v in FOLD_Q.split(",")])
    loops = arm.self_motion_loops(arm.fk(q))
    folds = sum(len(loop.folds) for loop in loops)
    assert len(loops) >= 2 and folds >= 2  # the pose was chosen for this
    assert f"{len(loops)} loops, {folds} folds" in out
    ((fig, _, kwargs),) = drawn
    # the start loop, found here independently: the loop one of whose rows is within a step of q
    near = [np.min(np.linalg.norm(np.remainder(lp.q - q + np.pi, 2 * np.pi) - np.pi, axis=1)) for lp in loops]
    start = int(np.argmin(near))
    assert near[start] <= MAX_STEP and kwargs["start_loop"] == start
    assert kwargs["intervals"] == arm.psi_intervals(arm.fk(q))
    axes = fig.axes[:7]
    for j, ax in enumerate(axes):
        for i, loop in enumerate(loops):
            lines = [ln for ln in ax.get_lines() if ln.get_gid() == f"loop{i}"]
            assert len(lines) == 1  # one line per loop per panel, broken by NaN at the wraps
            x, y = (np.asarray(v, dtype=float) for v in lines[0].get_data())
            ok = np.isfinite(x[:-1]) & np.isfinite(x[1:])
            assert np.all(np.abs(np.diff(x))[ok] < 180) and np.all(np.abs(np.diff(y))[ok] < 180)  # no wrap drawn
            assert np.isfinite(x).sum() == len(loop.q) + 1  # every row, and the first again: the loop closes
            marks = [ln for ln in ax.get_lines() if ln.get_gid() == f"folds{i}"]
            assert len(marks) == (1 if len(loop.folds) else 0)
            if len(loop.folds):
                mx, my = (np.asarray(v, dtype=float) for v in marks[0].get_data())
                np.testing.assert_allclose(mx, _wrapped_deg(loop.folds), atol=1e-9)
                np.testing.assert_allclose(my, _wrapped_deg(loop.fold_q[:, j]), atol=1e-9)
        widths = {ln.get_gid(): ln.get_linewidth() for ln in ax.get_lines() if str(ln.get_gid()).startswith("loop")}
        assert widths[f"loop{start}"] > max(w for g, w in widths.items() if g != f"loop{start}")
        bands = [p for p in ax.patches if p.get_gid() == "feasible"]
        assert len(bands) == len(kwargs["intervals"])
    labels = fig.legends[0].get_texts()
    assert any("start loop" in t.get_text() for t in labels)


def test_torus_polyline_breaks_at_the_wrap():
    from k1207.plot import torus_polyline

    x = np.array([3.0, 3.1, -3.1, -3.0])  # ψ crosses +π between rows 1 and 2
    y = np.array([0.0, 0.1, 0.2, 0.3])
    px, py = torus_polyline(x, y, closed=False)
    assert np.isnan(px[2]) and np.isnan(py[2]) and len(px) == 5
    np.testing.assert_allclose(px[[0, 1, 3, 4]], np.rad2deg(x))
    px, _ = torus_polyline(x, y)  # closed: back to row 0 crosses −π → +π again
    assert np.isnan(px).sum() == 2 and px[-1] == pytest.approx(np.rad2deg(3.0))


def test_self_motion_plot_of_an_arm_without_the_every_loop_search(tmp_path, capsys, drawn):
    from tests.test_kernels import _random_chain_urdf

    path = tmp_path / "random.urdf"
    path.write_text(_random_chain_urdf(np.random.default_rng(2)))
    flags = ["--urdf", str(path), "--shoulder", "l1", "--elbow", "l4", "--wrist", "l7", "--end-effector", "l7"]
    png = tmp_path / "sweep.png"
    assert main(["self-motion", "--n", "9", "--plot", str(png), *flags]) == 0
    captured = capsys.readouterr()
    assert "plotting the sweep from --q" in captured.err and "(the sweep from --q)" in captured.out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and drawn == []
