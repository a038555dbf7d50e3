"""k1207 validate: every backend agrees with Pinocchio, failures and missing backends are reported."""

from __future__ import annotations

import importlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pytest

from k1207 import urdf_text
from k1207.cli import main
from k1207.consumers import INSTALL_HINT, UrdfChain
from k1207.validate import (
    K1207_BACKENDS,
    Check,
    Skipped,
    fd_tolerance,
    validate_k1207,
    validate_urdf,
)

IN_CI = bool(os.environ.get("CI"))
CLOSED_FORM = importlib.util.find_spec("k1207.closed_form") is not None

_INERTIAL = '<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'


def toy_urdf(shoulder_axis: str = "0 0 1") -> str:
    """Three movable joints (revolute, continuous, prismatic), two fixed joints, a negative axis."""
    links = "".join(f'<link name="{n}">{_INERTIAL}</link>' for n in ("base", "upper", "bracket", "fore", "slider"))
    limit = '<limit lower="-2" upper="2" effort="1" velocity="1"/>'
    return f"""<?xml version="1.0"?>
<robot name="toy">
  {links}<link name="tool"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.3" rpy="0.3 -0.2 0.1"/><axis xyz="{shoulder_axis}"/>{limit}</joint>
  <joint name="mount" type="fixed"><parent link="upper"/><child link="bracket"/><origin xyz="0.4 0.05 0" rpy="0 0.5 0"/>
  </joint>
  <joint name="elbow" type="continuous"><parent link="bracket"/><child link="fore"/>
    <origin xyz="0 0 0.1" rpy="1.2 0 0"/><axis xyz="0 -1 0"/></joint>
  <joint name="extend" type="prismatic"><parent link="fore"/><child link="slider"/><origin xyz="0.2 0 0" rpy="0 0 0.7"/>
    <axis xyz="1 0 0"/><limit lower="-0.1" upper="0.3" effort="1" velocity="1"/></joint>
  <joint name="flange" type="fixed"><parent link="slider"/><child link="tool"/>
    <origin xyz="0 0.1 0.05" rpy="0.1 0.2 0.3"/></joint>
</robot>
"""


def _assert_complete(data: dict) -> None:
    """Every check passed; a backend either ran or is listed as skipped, and in CI none from the extra is."""
    assert data["checks"], "no check ran"
    failed = [c for c in data["checks"] if not c["passed"]]
    assert not failed, failed
    for c in data["checks"]:
        assert c["reference"] == "pinocchio"
        assert 0 <= c["max_abs_error"] <= c["tolerance"]
    ran = {c["against"] for c in data["checks"]}
    skipped = {s["against"]: s["reason"] for s in data["skipped"]}
    for name in K1207_BACKENDS if "K1207" in data["subject"] else ():
        assert name in ran or name in skipped, f"{name} neither ran nor was skipped"
    if IN_CI:
        missing = {k: v for k, v in skipped.items() if k != "closed form (eqs. 11–16)" or CLOSED_FORM}
        assert not missing, f"CI installs the validate extra, but these backends were skipped: {missing}"


@pytest.mark.parametrize("zero_offset", [False, True], ids=["offset", "zero_offset"])
def test_validate_in_process_all_checks_pass(capsys, zero_offset):
    argv = ["validate", "--n", "150", "--seed", "3", "--json"] + (["--zero-offset"] if zero_offset else [])
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["configurations"] == 150 and data["seed"] == 3
    _assert_complete(data)
    quantities = {c["quantity"] for c in data["checks"]}
    assert {"0T_i", "0J_7", "7J_7", "psi", "J_psi"} <= quantities
    if CLOSED_FORM:
        assert {"3J_3", "0J_0", "0P_3", "0R_3"} <= quantities
    else:
        assert {"against": "closed form (eqs. 11–16)", "reason": "k1207.closed_form not available"} in data["skipped"]


def test_validate_subprocess_json():
    exe = shutil.which("k1207")
    cmd = [exe] if exe else [sys.executable, "-m", "k1207.cli"]
    proc = subprocess.run([*cmd, "validate", "--n", "50", "--json"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = json.loads(proc.stdout)
    assert data["configurations"] == 50
    assert set(data) >= {"configurations", "seed", "checks", "skipped"}
    assert set(data["checks"][0]) >= {"quantity", "reference", "against", "max_abs_error", "tolerance", "passed"}
    _assert_complete(data)


def test_table_is_readable(capsys):
    assert main(["validate", "--n", "20"]) == 0
    out = capsys.readouterr().out
    assert "max |error|" in out and "tolerance" in out and "all passed" in out
    assert "pinocchio" in out and "central differences" in out


def test_a_failing_check_fails_the_command(capsys, monkeypatch):
    def wrong(ctx):
        run = ctx.run("deliberately wrong")
        run.add("0T_i", ctx.reference["0T_i"] + 1e-9, np.arange(len(ctx.Q)))
        return run.checks

    monkeypatch.setitem(K1207_BACKENDS, "deliberately wrong", wrong)
    assert main(["validate", "--n", "10", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    bad = [c for c in data["checks"] if c["against"] == "deliberately wrong"]
    assert len(bad) == 1 and not bad[0]["passed"] and bad[0]["max_abs_error"] == pytest.approx(1e-9)


def test_missing_backend_is_listed_with_install_hint(monkeypatch):
    real = importlib.import_module

    def no_mujoco(name, *args, **kwargs):
        if name == "mujoco":
            raise ImportError("No module named 'mujoco'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", no_mujoco)
    report = validate_k1207(n=10)
    skipped = {s.against: s.reason for s in report.skipped}
    assert "mujoco" in skipped and INSTALL_HINT in skipped["mujoco"]
    assert all(c.against != "mujoco" for c in report.checks)
    assert report.passed  # the others still ran and agree
    assert main(["validate", "--n", "10", "--strict"]) == 1  # --strict: a skipped backend is a failure


def test_nan_is_a_failure_not_a_pass():
    assert not Check("psi", "x", float("inf"), 1e-12, 1).passed
    assert Check("psi", "x", 0.0, 1e-12, 1).to_dict()["passed"]


@pytest.mark.parametrize("h", [1e-7, 1e-6, 1e-5, 1e-4])
def test_fd_tolerance_bounds_central_differences_of_sin(h):
    x = np.linspace(-3, 3, 2001)
    fd = (np.sin(x + h) - np.sin(x - h)) / (2 * h)
    assert np.max(np.abs(fd - np.cos(x))) <= fd_tolerance(h, 1.0, 1.0)


# -- --urdf ---------------------------------------------------------------------------------------


def test_urdf_toy_chain_all_consumers_agree(tmp_path, capsys):
    path = tmp_path / "toy.urdf"
    path.write_text(toy_urdf())
    assert main(["validate", "--urdf", str(path), "--n", "200", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    _assert_complete(data)
    against = {c["against"] for c in data["checks"]}
    skipped = {s["against"] for s in data["skipped"]}  # (in CI none may be: _assert_complete)
    for name in ("yourdfpy", "mujoco", "roboticstoolbox (URDF)"):
        assert name in against or name in skipped, f"{name} neither ran nor was reported skipped"
    assert "ee = 'tool'" in data["notes"]["frames"]  # the deepest leaf, behind a fixed joint
    assert {c["quantity"] for c in data["checks"]} >= {"0T_f", "0J_ee", "eeJ_ee"}


def test_urdf_zero_offset_arm_with_frames(tmp_path):
    path = tmp_path / "zero.urdf"
    path.write_text(urdf_text(zero_offset=True))
    report = validate_urdf(path, n=100, frames=["link_1", "link_4", "link_7"], end_effector="link_4")
    assert report.passed and report.checks
    assert "ee = 'link_4'" in report.notes["frames"]


def test_urdf_crooked_axis_disagreement_is_caught(tmp_path):
    """roboticstoolbox's URDF reader mis-handles joint axes that are not ±x, ±y, ±z (upstream issue 253,
    unmerged PR 441): its child frames come out rotated. The report must show it; if a future
    roboticstoolbox fixes this, this test fails and should be turned into an agreement test."""
    pytest.importorskip("roboticstoolbox")
    path = tmp_path / "crooked.urdf"
    path.write_text(toy_urdf(shoulder_axis="0 0.6 0.8"))
    report = validate_urdf(path, n=20)
    verdict = {(c.against, c.quantity): c.passed for c in report.checks}
    assert verdict[("yourdfpy", "0T_f")] and verdict[("central differences", "0J_ee")]
    assert not verdict[("roboticstoolbox (URDF)", "0T_f")]
    assert "shoulder" in report.notes["axes"]
    assert main(["validate", "--urdf", str(path), "--n", "5"]) == 1


def test_urdf_options_are_checked(tmp_path, capsys):
    path = tmp_path / "toy.urdf"
    path.write_text(toy_urdf())
    with pytest.raises(ValueError, match="unknown link"):
        validate_urdf(path, n=5, frames=["nope"])
    with pytest.raises(SystemExit):
        main(["validate", "--urdf", str(path), "--zero-offset"])
    assert "--zero-offset applies to the K-1207" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["validate", "--frames", "link_1"])
    assert main(["validate", "--n", "0"]) == 2
    assert "at least 1" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<robot name='r'><link name='a'/><link name='b'/></robot>", "exactly one root"),
        ("<notrobot/>", "not a URDF"),
        ("<robot", "cannot read URDF"),
        (
            "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='floating'>"
            "<parent link='a'/><child link='b'/></joint></robot>",
            "supported: fixed",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
            "<parent link='a'/><child link='b'/><mimic joint='k'/></joint></robot>",
            "mimic",
        ),
    ],
)
def test_bad_urdf_is_a_clear_error(tmp_path, text, message):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        UrdfChain.read(path)


def test_the_k1207_urdf_read_by_the_consumers_is_generated_and_removed(monkeypatch, tmp_path):
    """The library never reads the checkout: it writes urdf_text() to a temporary file and deletes it
    (that the committed urdf/ files equal urdf_text() is tests/test_urdf.py's check)."""
    import k1207.validate as validate

    monkeypatch.chdir(tmp_path)  # no urdf/ next to the working directory either
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    report = validate.validate_k1207(n=10)
    assert report.urdf.startswith("generated by k1207.urdf_text()")
    assert report.passed and any(c.against == "yourdfpy" for c in report.checks)  # yourdfpy read the temporary file
    assert list(scratch.iterdir()) == []  # and it is removed afterwards


def test_the_library_does_not_read_the_repository():
    """No module reaches outside the package directory through its own path (Path(__file__).parents[n > 0])."""
    import re
    from pathlib import Path

    import k1207

    package = Path(k1207.__file__).resolve().parent
    pattern = re.compile(r"__file__\)?(\.resolve\(\))?\.parents?\[([0-9]+)\]|__file__.*\.parent\.parent")
    offenders = []
    for path in sorted(package.rglob("*.py")):
        depth = len(path.relative_to(package).parts) - 1  # parents[depth] is the package directory itself
        for m in pattern.finditer(path.read_text(encoding="utf-8")):
            if m.group(2) is None or int(m.group(2)) > depth:
                offenders.append(f"{path.relative_to(package)}: {m.group(0)}")
    assert not offenders, offenders


def test_closed_form_missing_is_skipped_with_reason(monkeypatch):
    import k1207

    monkeypatch.setitem(sys.modules, "k1207.closed_form", None)  # makes the import fail
    monkeypatch.delattr(k1207, "closed_form", raising=False)
    report = validate_k1207(n=5)
    assert Skipped("closed form (eqs. 11–16)", "k1207.closed_form not available") in report.skipped
    assert all(not c.against.startswith("closed form") for c in report.checks)


def test_reference_is_the_pinocchio_backend_and_the_fast_kernels_are_checked(monkeypatch):
    """Perturb only the compiled kernels: their rows must fail and nothing else, which can only happen
    when the reference values come from the Pinocchio path and not from the default fast backend."""
    from k1207.evaluators.compiled import CompiledEvaluator

    report = validate_k1207(n=20)
    assert "backend='pinocchio'" in report.reference_arm and report.to_dict()["reference_arm"] == report.reference_arm
    fast = {c.quantity: c.passed for c in report.checks if c.against == "k1207 fast kernels"}
    assert fast == {"0T_i": True, "0J_7": True, "7J_7": True, "psi": True, "J_psi": True}

    real = CompiledEvaluator._batch

    def shifted(self, Q, what, a=-1, r=-1):
        res = real(self, Q, what, a, r)
        res["frames"] += 1e-9
        return res

    monkeypatch.setattr(CompiledEvaluator, "_batch", shifted)
    report = validate_k1207(n=20)
    failed = {(c.against, c.quantity) for c in report.checks if not c.passed}
    assert failed == {("k1207 fast kernels", "0T_i")}


# -- --urdf with S, E, W, and --panda ---------------------------------------------------------------

SEW_OPTIONS = ["--shoulder", "link_1", "--elbow", "link_4", "--wrist", "link_7"]


def _reversed_joints(text: str) -> str:
    """The same robot with its <joint> elements in reverse document order (q is then ordered differently)."""
    import xml.etree.ElementTree as ET

    robot = ET.fromstring(text)
    joints = robot.findall("joint")
    for joint in joints:
        robot.remove(joint)
    robot.extend(joints[::-1])
    return ET.tostring(robot, encoding="unicode")


@pytest.mark.parametrize("order", ["document", "reversed"])
def test_urdf_with_sew_points_compares_psi_across_consumers(tmp_path, capsys, order):
    text = urdf_text(zero_offset=True)
    path = tmp_path / "zero.urdf"
    path.write_text(text if order == "document" else _reversed_joints(text))
    assert main(["validate", "--urdf", str(path), *SEW_OPTIONS, "--n", "120", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    _assert_complete(data)
    assert "shoulder='link_1'" in data["reference_arm"] and "ee = 'link_7'" in data["notes"]["frames"]
    rows = {(c["against"], c["quantity"]) for c in data["checks"]}
    skipped = {s["against"] for s in data["skipped"]}
    expected = {("yourdfpy", "psi"), ("mujoco", "psi"), ("mujoco", "J_psi"), ("central differences", "J_psi")}
    expected |= {("roboticstoolbox (URDF)", "psi"), ("roboticstoolbox (URDF)", "J_psi")}
    assert {r for r in expected if r[0] not in skipped} <= rows
    psi = [c for c in data["checks"] if c["quantity"] == "psi"]
    assert all(0 < c["configurations"] < 120 for c in psi)  # well-conditioned rows only, and some


def test_urdf_psi_check_fails_for_an_arm_of_another_urdf(tmp_path):
    """The arm is the offset K-1207, the URDF the zero-offset one: ψ and J^ψ must disagree (the poses agree)."""
    from k1207 import SEWArm

    path = tmp_path / "zero.urdf"
    path.write_text(urdf_text(zero_offset=True))
    offset = tmp_path / "offset.urdf"
    offset.write_text(urdf_text())
    arm = SEWArm.from_urdf(offset, shoulder="link_1", elbow="link_4", wrist="link_7", end_effector="link_7")
    report = validate_urdf(path, n=30, arm=arm)
    verdict = {(c.against, c.quantity): c.passed for c in report.checks}
    assert verdict[("yourdfpy", "0T_f")] and not verdict[("yourdfpy", "psi")]
    assert not verdict[("central differences", "J_psi")]


def test_validate_options_for_sew_points_are_checked(tmp_path, capsys):
    path = tmp_path / "zero.urdf"
    path.write_text(urdf_text(zero_offset=True))
    assert main(["validate", "--urdf", str(path), "--shoulder", "link_1", "--n", "5"]) == 2
    assert "--urdf needs --elbow, --wrist" in capsys.readouterr().err
    for argv in (["--shoulder", "link_1"], ["--sew", "stereographic"], ["--lock", "joint_1"]):
        with pytest.raises(SystemExit):
            main(["validate", *argv])
        assert "need" in capsys.readouterr().err
    with pytest.raises(ValueError, match="locked joint"):
        validate_urdf(path, n=5, locked_joints=["nope"])


def _panda_or_skip() -> None:
    try:
        from k1207.arms import panda_urdf_path

        panda_urdf_path()
    except ModuleNotFoundError:
        if IN_CI:
            raise
        pytest.skip("example-robot-data not installed (extra 'panda')")


@pytest.mark.parametrize("sew", ["conventional", "stereographic"])
def test_validate_panda(capsys, sew):
    """The Panda: fingers locked (one is a mimic joint), meshes the consumers cannot resolve are dropped."""
    _panda_or_skip()
    assert main(["validate", "--panda", "--sew", sew, "--n", "60", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    _assert_complete(data)
    assert data["subject"] == "k1207 validate --panda" and "panda_hand_tcp" in data["reference_arm"]
    assert "locked at 0: panda_finger_joint1, panda_finger_joint2" in data["notes"]["joints"]
    quantities = {(c["against"], c["quantity"]) for c in data["checks"]}
    assert ("central differences", "J_psi") in quantities and ("yourdfpy", "psi") in quantities
    if sew == "stereographic":
        assert "StereographicSEW" in data["reference_arm"] and "ŵ − ê_t" in data["notes"]["psi, J_psi"]
