"""run.sh, the main job: its help writes nothing, and it passes the arm to the viewer page.

A stand-in ``k1207`` on PATH (in a venv that looks installed) records how run.sh calls it, so no
package is installed here.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from .conftest import REPO


@pytest.fixture()
def clone(tmp_path: Path) -> Path:
    """run.sh and scripts/env.sh in a directory of their own, with the pyproject they check."""
    for name in ("run.sh", "pyproject.toml", "scripts/env.sh"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(REPO / name, tmp_path / name)
    return tmp_path


def _fake_venv(root: Path, extras: str) -> Path:
    venv = root / "venv"
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").write_text("#!/bin/sh\nexit 0\n")
    k1207 = venv / "bin" / "k1207"
    k1207.write_text(f'#!/bin/sh\necho "$@" >> {root}/calls\n')
    for f in (venv / "bin" / "python", k1207):
        f.chmod(0o755)
    stamp = venv / f".k1207-installed-{extras.replace(',', '-')}"
    stamp.touch()
    os.utime(stamp, (os.path.getmtime(root / "pyproject.toml") + 10,) * 2)
    return venv


def _run(clone: Path, *args: str, venv: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "KEXTRAS"} | {"K1207_VENV": str(venv)}
    return subprocess.run(
        ["bash", str(clone / "run.sh"), *args], capture_output=True, text=True, env=env, timeout=60, check=False
    )


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_prints_usage_and_writes_nothing(clone, flag):
    venv = clone / "no-venv"
    result = _run(clone, flag, venv=venv)
    assert result.returncode == 0 and "usage: bash run.sh" in result.stdout
    assert not venv.exists() and not (clone / "out").exists() and not (clone / ".venv").exists()


@pytest.mark.parametrize(
    ("args", "extras", "page", "view_args"),
    [
        ([], "viewer", "k1207.html", ""),
        (["--panda"], "viewer,panda", "panda.html", "--panda"),
        (
            ["--q", "-0.3,0.5,0,1.2,0,0.4,0", "--json", "--zero-offset"],
            "viewer",
            "k1207.html",
            "--q -0.3,0.5,0,1.2,0,0.4,0 --zero-offset",
        ),
    ],
)
def test_the_viewer_page_is_of_the_arm_asked_for(clone, args, extras, page, view_args):
    venv = _fake_venv(clone, extras)  # only these extras count as installed: nothing of the tests
    result = _run(clone, *args, venv=venv)
    assert result.returncode == 0, result.stderr
    assert "installing" not in result.stderr
    fk, view = (clone / "calls").read_text().splitlines()
    assert fk == " ".join(["fk", *args])
    assert view == f"view --html {clone / 'out' / page}" + (f" {view_args}" if view_args else "")


def test_the_main_job_installs_the_viewer_extra_only_and_says_so(clone):
    venv = _fake_venv(clone, "test,validate,panda")  # another stamp: run.sh must install k1207[viewer]
    result = _run(clone, venv=venv)
    assert "installing k1207[viewer] into" in result.stderr.splitlines()[0]
