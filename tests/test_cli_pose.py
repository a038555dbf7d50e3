"""The command line as a user meets it: pose input and the fk → ik round trip, argument checks, errors."""

from __future__ import annotations

import json
import math
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from k1207 import K1207, urdf_text
from k1207.cli import PANDA_READY_Q, SAMPLE_Q, default_q, main
from k1207.report import matrix_from_quaternion, matrix_from_rpy, quaternion_from_matrix, rpy_from_matrix

from .conftest import REPO

Q = "0.3,-0.6,0.4,1.2,-0.5,0.7,0.2"


def _run(*argv: str, **kwargs) -> subprocess.CompletedProcess:
    """``k1207 argv`` in a fresh interpreter (fd-level stdout/stderr, as a shell sees them)."""
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    cmd = [sys.executable, "-c", "import sys; from k1207.cli import main; sys.exit(main())", *argv]
    streams = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, **kwargs}
    return subprocess.run(cmd, text=True, env=env, timeout=120, check=False, **streams)


def _usage_error(argv: list[str], capsys) -> str:
    """stderr of an argument error: exit status 2 and the subcommand's usage."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"usage: k1207 {argv[0]}" in err, err
    return err


def _ik_q(out: str) -> np.ndarray:
    line = next(ln for ln in out.splitlines() if ln.startswith("q [rad]"))
    return np.array([float(v) for v in line.split()[2:]])


# -- pose forms, against Pinocchio's own conversions (an independent implementation) -----------------


@pytest.mark.parametrize("rpy", [(0.3, -0.4, 1.1), (-2.9, 1.2, 3.0), (0.0, math.pi / 2, 0.4), (1.0, -math.pi / 2, 0)])
def test_rpy_and_quaternion_agree_with_pinocchio(rpy):
    R = matrix_from_rpy(rpy)
    # tolerance 1e-15: the two formulas round differently; measured ≤ 3e-16
    np.testing.assert_allclose(R, pin.rpy.rpyToMatrix(*rpy), atol=1e-15)
    # the URDF convention written out: Rz(yaw) Ry(pitch) Rx(roll)
    r, p, y = rpy
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-15)
    # back to rpy: the same rotation (at gimbal lock the angles differ, the matrix does not); measured ≤ 1e-15
    np.testing.assert_allclose(matrix_from_rpy(rpy_from_matrix(R)), R, atol=1e-12)
    wxyz = quaternion_from_matrix(R)
    quat = pin.Quaternion(R)
    assert wxyz[0] >= 0
    np.testing.assert_allclose(np.abs(wxyz), np.abs([quat.w, quat.x, quat.y, quat.z]), atol=1e-15)
    np.testing.assert_allclose(matrix_from_quaternion(wxyz), R, atol=1e-15)


def test_fk_json_gives_the_pose_in_every_form(capsys):
    assert main(["fk", "--q", Q, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    T = np.array(data["T07"])
    pose = data["pose"]
    np.testing.assert_array_equal(np.array(pose["T"]).reshape(4, 4), T)
    np.testing.assert_array_equal(pose["xyz"], T[:3, 3])
    np.testing.assert_allclose(pose["rpy"], pin.rpy.matrixToRpy(T[:3, :3]), atol=1e-14)
    np.testing.assert_allclose(matrix_from_quaternion(pose["quat"]), T[:3, :3], atol=1e-15)


# -- the round trip: fk's printed text back into ik ------------------------------------------------


def test_fk_text_runs_back_through_ik_as_xyz_rpy(capsys):
    assert main(["fk", "--q", Q]) == 0
    out = capsys.readouterr().out
    command = out.splitlines()[-1].strip()
    assert command.startswith("k1207 ik --xyz ") and " --rpy " in command and " --psi " in command
    assert main(shlex.split(command)[1:]) == 0  # negative values after a space, as printed
    q = _ik_q(capsys.readouterr().out)
    arm = K1207()
    q0 = np.array([float(v) for v in Q.split(",")])
    # 9 printed decimals: the target differs from fk(q0) by ≤ 5e-10 per number; measured 4e-10
    assert np.abs(arm.fk(q) - arm.fk(q0)).max() <= 5e-9
    assert abs(arm.elbow_angle(q) - arm.elbow_angle(q0)) <= 5e-9


def test_fk_matrix_as_printed_runs_back_through_ik_as_T(capsys):
    """fk prints 0T7 to 6 decimals; pasted into --T the rotation is projected onto SO(3) with one note."""
    assert main(["fk", "--q", Q]) == 0
    lines = capsys.readouterr().out.splitlines()
    at = lines.index("0T7 (metres):")
    numbers = [v for row in lines[at + 1 : at + 5] for v in row.split()]
    psi = re.search(r"ψ = (\S+) rad", "\n".join(lines)).group(1)
    assert main(["ik", "--T", ",".join(numbers), "--psi", psi]) == 0  # first number may be negative: space
    captured = capsys.readouterr()
    notes = [ln for ln in captured.err.splitlines() if ln]
    assert len(notes) == 1 and "projected onto SO(3)" in notes[0]
    arm = K1207()
    q = _ik_q(captured.out)
    T = np.array([float(v) for v in numbers]).reshape(4, 4)
    # ik solves the projected target to 1e-12; q is printed to 9 decimals (fk moves ≤ ~2e-9): measured 1.5e-10
    assert np.abs(arm.fk(q)[:3, 3] - T[:3, 3]).max() <= 5e-9
    assert np.abs(arm.fk(q)[:3, :3] - T[:3, :3]).max() <= 5e-6


def test_quaternion_and_rpy_ask_for_the_same_pose(capsys):
    rpy = (0.2, 1.1, -0.3)
    quat = quaternion_from_matrix(pin.rpy.rpyToMatrix(*rpy))
    xyz = "0.4,0.1,0.6"
    assert main(["ik", "--xyz", xyz, "--rpy", ",".join(map(repr, rpy)), "--psi", "0.4"]) == 0
    q_rpy = _ik_q(capsys.readouterr().out)
    assert main(["ik", "--xyz", xyz, "--quat", ",".join(str(float(v)) for v in quat), "--psi", "0.4"]) == 0
    q_quat = _ik_q(capsys.readouterr().out)
    arm = K1207()
    # both solved to tol 1e-12; printed q has 9 decimals (fk moves ≤ ~1e-8 per 1e-9 rad of q)
    np.testing.assert_allclose(arm.fk(q_rpy), arm.fk(q_quat), atol=1e-7)
    np.testing.assert_allclose(arm.fk(q_rpy)[:3, :3], pin.rpy.rpyToMatrix(*rpy), atol=1e-7)


def test_rpy_in_degrees(capsys):
    assert main(["ik", "--xyz", "0.4,0.1,0.6", "--rpy", "10,60,-20", "--deg", "--psi", "20"]) == 0
    q = np.deg2rad([float(v) for v in capsys.readouterr().out.split("q [deg]")[1].split("\n")[0].split()])
    R = pin.rpy.rpyToMatrix(*np.deg2rad([10, 60, -20]))
    np.testing.assert_allclose(K1207().fk(q)[:3, :3], R, atol=1e-5)  # q printed to 1e-6 deg


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--T", ",".join(["1", "0", "0", "0.5", "0", "1", "0.001", "0", "0", "0", "1", "0.3", "0", "0", "0", "1"])],
            "not a rotation",
        ),
        (["--T", "-1,0,0,0.5,0,1,0,0,0,0,1,0.3,0,0,0,1"], "not a rotation"),  # det R = −1
        (["--xyz", "0.5,0,0.3", "--quat", "1,0,0,0.1"], "unit quaternion"),
    ],
)
def test_a_pose_that_is_not_rigid_is_refused(argv, message, capsys):
    status = None
    try:
        status = main(["ik", *argv, "--psi", "0"])
    except SystemExit as exc:
        status = exc.code
    assert status == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["--psi", "0"],
        ["--xyz", "0.5,0,0.3", "--psi", "0"],
        ["--xyz", "0.5,0,0.3", "--rpy", "0,0,0", "--quat", "1,0,0,0", "--psi", "0"],
        ["--T", ",".join(["0"] * 16), "--xyz", "0,0,0", "--rpy", "0,0,0", "--psi", "0"],
    ],
)
def test_exactly_one_pose_form_is_needed(argv, capsys):
    err = _usage_error(["ik", *argv], capsys)
    assert "--xyz" in err and "--T" in err


# -- arguments ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["fk", "--q", "-0.3,-0.6,0.4,1.2,-0.5,0.7,0.2"],
        ["fk", "--q", "-.3,-0.6,0.4,1.2,-0.5,0.7,0.2", "--json"],
        ["self-motion", "--q", "-0.3,-0.6,0.4,1.2,-0.5,0.7,0.2", "--n", "5"],
        ["ik", "--T", "-1,0,0,0.3,0,-1,0,0.2,0,0,1,0.7,0,0,0,1", "--psi", "-0.5", "--q0", "-0.3,0,0,1,0,0,0"],
        ["ik", "--xyz", "-0.3,-0.2,0.6", "--rpy", "-0.1,-0.2,-0.3", "--psi", "-0.5"],
        ["ik", "--xyz", "-0.3,-0.2,0.6", "--quat", "-1,0,0,0", "--psi", "-1e-1"],
    ],
)
def test_negative_values_after_a_space(argv, capsys):
    """argparse alone reads '-0.3,…' as an option ('expected one argument')."""
    assert main(argv) in (0, 1)  # ik may find no solution (1); an argument error would exit 2
    assert "expected one argument" not in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["ik", "--xyz", "0.5,0,0.3", "--rpy", "0,0,0", "--psi", "0", "--q0", "0,0,0"], "--q0"),
        (["ik", "--xyz", "0.5,0,0.3", "--rpy", "0,0", "--psi", "0"], "--rpy"),
        (["ik", "--xyz", "0.5,0.3", "--rpy", "0,0,0", "--psi", "0"], "--xyz"),
        (["ik", "--xyz", "0.5,0,0.3", "--quat", "1,0,0", "--psi", "0"], "--quat"),
        (["ik", "--T", "1,0,0", "--psi", "0"], "--T"),
        (["fk", "--q", "1,2,3"], "--q"),
        (["fk", "--q", "1,,2,3,4,5,6"], "--q"),  # an empty field is refused, not dropped
        (["fk", "--q", "1,2,3,4,5,6,7,"], "--q"),
        (["fk", "--q", "1,2,3,nan,5,6,7"], "--q"),
        (["fk", "--q", "1,2,3,inf,5,6,7"], "--q"),
        (["ik", "--xyz", "0.5,0,0.3", "--rpy", "0,0,0", "--psi", "nan"], "--psi"),
        (["ik", "--xyz", "0.5,0,0.3", "--rpy", "0,0,0", "--psi", "0", "--tol", "0"], "--tol"),
        (["ik", "--xyz", "0.5,0,0.3", "--rpy", "0,0,0", "--psi", "0", "--tol", "-1"], "--tol"),
        (["ik", "--xyz", "0.5,0,0.3", "--rpy", "0,0,0", "--psi", "0", "--tol", "nan"], "--tol"),
        (["self-motion", "--n", "1"], "--n"),
        (["self-motion", "--n", "-5"], "--n"),
        (["view", "--repetitions", "-1"], "--repetitions"),
        (["view", "--repetitions", "0"], "--repetitions"),
        (["view", "--frames", "1"], "--frames"),
        (["view", "--frames", "100000000"], "--frames"),
        (["view", "--fps", "0"], "--fps"),
        (["view", "--fps", "inf"], "--fps"),
        (["view", "--sweep", "-0.5"], "--sweep"),
        (["view", "--sweep", "nan"], "--sweep"),
        (["view", "--animate-joint", "0"], "--animate-joint"),
        (["screenshot", "--out", "x.png", "--size", "0x10"], "--size"),
        (["screenshot", "--out", "x.png", "--size", "99999x10"], "--size"),
        (["validate", "--seed", "-1"], "--seed"),
    ],
)
def test_every_flag_is_named_in_its_own_error_with_the_subcommand_usage(argv, flag, capsys):
    err = _usage_error(argv, capsys)
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"k1207 {argv[0]}: error:") and flag in last, last


def test_angles_beyond_two_pi_without_deg_warn(capsys):
    assert main(["fk", "--q", "10,20,30,40,50,60,70", "--json"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "--q" in err and "--deg" in err
    assert main(["fk", "--q", "10,20,30,40,50,60,70", "--deg", "--json"]) == 0
    assert capsys.readouterr().err == ""
    main(["ik", "--xyz", "0.4,0.1,0.6", "--rpy", "0,90,0", "--psi", "30"])
    err = capsys.readouterr().err
    assert "--rpy" in err and "--psi" in err and err.count("add --deg") == 2


def test_psi_outside_pi_is_wrapped_with_a_note(capsys):
    assert main(["fk", "--q", Q]) == 0
    command = shlex.split(capsys.readouterr().out.splitlines()[-1])
    psi = float(command[command.index("--psi") + 1])
    command[command.index("--psi") + 1] = repr(psi + 2 * math.pi)  # beyond π, within 2π: a note only
    assert main(command[1:]) == 0
    captured = capsys.readouterr()
    assert "note" in captured.err and "wrapped" in captured.err and "warning" not in captured.err
    assert f"psi = {psi:+.9f} rad" in captured.out


def test_each_arm_s_default_configuration_is_inside_its_limits(tmp_path):
    arm = K1207()
    arms = {"k1207": arm}
    try:
        from k1207.arms import panda

        arms["panda"] = panda()
    except ModuleNotFoundError:
        pass
    path = tmp_path / "k.urdf"
    path.write_text(urdf_text().replace('lower="-3.14159', 'lower="-1.0'))
    from k1207 import SEWArm

    arms["urdf"] = SEWArm.from_urdf(path, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7")
    for name, a in arms.items():
        q = default_q(a)
        lo, hi = a.model.lowerPositionLimit, a.model.upperPositionLimit
        assert np.all(lo <= q) and np.all(q <= hi), (name, q, lo, hi)
        a.elbow_angle(q)  # ψ defined there
    np.testing.assert_array_equal(default_q(arm), SAMPLE_Q)
    if "panda" in arms:
        np.testing.assert_array_equal(default_q(arms["panda"]), PANDA_READY_Q)


def test_version(capsys):
    from k1207 import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"k1207 {__version__}"


def test_unknown_argument_shows_the_subcommand_usage(capsys):
    err = _usage_error(["fk", "--bogus"], capsys)
    assert "--bogus" in err


# -- URDF files ----------------------------------------------------------------------------------------

_FRAMES = ["--shoulder", "a", "--elbow", "b", "--wrist", "c", "--end-effector", "d"]


def _chain_urdf(n: int) -> str:
    links = "".join(f'<link name="l{k}"/>' for k in range(n + 1))
    joints = "".join(
        f'<joint name="j{k}" type="revolute"><parent link="l{k}"/><child link="l{k + 1}"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="0 {k % 2} {1 - k % 2}"/>'
        '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        for k in range(n)
    )
    return f'<robot name="chain">{links}{joints}</robot>'


def test_a_non_7_dof_urdf_points_to_lock(tmp_path, capsys):
    path = tmp_path / "eight.urdf"
    path.write_text(_chain_urdf(8))
    frames = ["--shoulder", "l1", "--elbow", "l4", "--wrist", "l7", "--end-effector", "l8"]
    assert main(["fk", "--urdf", str(path), *frames]) == 2
    err = capsys.readouterr().err
    assert "--lock" in err and "locked_joints" not in err
    assert main(["fk", "--urdf", str(path), *frames, "--lock", "j7"]) == 0


@pytest.mark.parametrize(
    "text",
    [
        "garbage, not XML",
        "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/><child link='zz'/></joint>",
        "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/><child link='zz'/>"
        "</joint></robot>",
        "<notrobot/>",
    ],
)
def test_a_bad_urdf_gives_one_line_and_nothing_from_the_c_parser(text, tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    result = _run("fk", "--urdf", str(path), *_FRAMES)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("k1207 fk: error:") and str(path) in lines[0], result.stderr


# -- self-motion ----------------------------------------------------------------------------------------


def test_self_motion_from_a_singular_start_fails_once_without_nan_rows():
    result = _run("self-motion", "--q", "0,0,0,0,0,0,0")
    assert result.returncode != 0
    assert "nan" not in result.stdout.lower() and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "singular" in lines[0], result.stderr


def test_self_motion_table_says_what_it_shows_in_one_unit(capsys):
    assert main(["self-motion", "--q", Q]) == 0
    out = capsys.readouterr().out
    assert "showing 13 of 181 samples" in out and "psi and q1 … q7 in rad" in out
    assert "[deg]" not in out
    rows = [ln.split() for ln in out.splitlines() if re.match(r"^\s*[+-]\d+\.\d{4}\s", ln)]
    assert len(rows) == 13
    assert float(rows[0][0]) == pytest.approx(-math.pi, abs=1e-4)  # ψ in rad, as the q columns
    assert main(["self-motion", "--q", Q, "--deg", "--n", "19"]) == 0
    out = capsys.readouterr().out
    assert "showing" in out and "in deg" in out
    rows = [ln.split() for ln in out.splitlines() if re.match(r"^\s*[+-]\d+\.\d{4}\s", ln)]
    assert float(rows[0][0]) == pytest.approx(-180.0, abs=1e-4)


# -- outputs ---------------------------------------------------------------------------------------------


def _outputs(target: str) -> list[list[str]]:
    return [
        ["urdf", "-o", target],
        ["view", "--html", target],
        ["self-motion", "--n", "5", "--plot", target],
        ["screenshot", "--out", target],
    ]


@pytest.mark.parametrize("index", range(4), ids=["urdf", "view", "self-motion", "screenshot"])
@pytest.mark.parametrize("kind", ["directory", "missing-parent", "unwritable"])
def test_bad_output_paths_give_one_line_and_exit_2(index, kind, tmp_path):
    target = {
        "directory": str(tmp_path),
        "missing-parent": str(tmp_path / "no" / "such" / "out.png"),
        "unwritable": "/proc/k1207-out.png",  # not writable even as root
    }[kind]
    result = _run(*_outputs(target)[index])
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert "error:" in last and target in last, result.stderr
    assert not (tmp_path / "no").exists()  # missing directories are not created


def test_a_full_disk_on_stdout_is_one_line():
    with open("/dev/full", "w") as full:
        result = _run("urdf", stdout=full, stderr=subprocess.PIPE)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "No space left" in lines[0], result.stderr


def test_a_closed_pipe_ends_quietly():
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    cmd = [sys.executable, "-c", "import sys; from k1207.cli import main; sys.exit(main())", "urdf"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    proc.stdout.close()  # as `k1207 urdf | head -0`: the reader is gone before the write
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 1
    assert err == ""


# -- JSON ------------------------------------------------------------------------------------------------


def _strict(text: str) -> dict:
    def refuse(name: str) -> None:
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def test_a_failed_ik_writes_standard_json(capsys):
    assert main(["ik", "--xyz", "5,0,0", "--rpy", "0,0,0", "--psi", "0", "--json"]) == 1
    data = _strict(capsys.readouterr().out)
    assert data["success"] is False and data["position_residual"] is None


def test_a_self_motion_that_stops_writes_standard_json(capsys):
    assert main(["self-motion", "--n", "7", "--json"]) == 0
    _strict(capsys.readouterr().out)


def test_an_undefined_psi_writes_standard_json(capsys):
    assert main(["fk", "--q", "0,0,0,0,0,0,0", "--zero-offset", "--json"]) == 0
    data = _strict(capsys.readouterr().out)
    assert data["psi"] is None


def test_the_help_shows_no_equals_workaround(capsys):
    with pytest.raises(SystemExit):
        main(["ik", "--help"])
    out = capsys.readouterr().out
    assert "--T=" not in out and "--xyz" in out and "--quat" in out and "Rz(Y)·Ry(P)·Rx(R)" in out


def test_readme_and_docs_do_not_need_the_equals_workaround():
    for path in [REPO / "README.md", *(REPO / "docs").glob("*.md")]:
        assert "--T=" not in Path(path).read_text(encoding="utf-8"), path
