"""The lean install: the core needs pin, numpy and numba; each optional part names its extra in one line.

Missing extras are simulated in a fresh interpreter: a module is blocked with ``sys.modules[name] =
None`` (``import`` then raises ImportError), a data package by making ``importlib.metadata`` not
find its distribution.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

from k1207.cli import EXTRAS

from .conftest import REPO

PREAMBLE = """
import sys, importlib.metadata as md
blocked = {blocked!r}
for name in blocked:
    if name.startswith("dist:"):
        real = md.distribution
        def distribution(n, _real=real, _name=name[5:]):
            if n == _name:
                raise md.PackageNotFoundError(n)
            return _real(n)
        md.distribution = distribution
    else:
        sys.modules[name] = None
from k1207.cli import main
status = main({argv!r})
loaded = sorted(m for m in {watch!r} if sys.modules.get(m) is not None)
print("LOADED", loaded, file=sys.stderr)
sys.exit(status)
"""

ALL_OPTIONAL = [m for mods in EXTRAS.values() for m in mods] + ["trimesh", "scipy", "sympy"]


def _run(argv: list[str], blocked: list[str], watch: list[str] = ()) -> subprocess.CompletedProcess:
    code = PREAMBLE.format(blocked=blocked, argv=argv, watch=list(watch))
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300, check=False
    )


def _errors(result: subprocess.CompletedProcess) -> list[str]:
    return [ln for ln in result.stderr.splitlines() if ln and not ln.startswith("LOADED")]


@pytest.mark.parametrize(
    ("argv", "extra", "blocked"),
    [
        (["view", "--html", "x.html"], "viewer", ["meshcat"]),
        (["view", "--html", "x.html"], "viewer", ["PIL"]),
        (["screenshot", "--out", "x.png"], "viewer", ["meshcat"]),
        (["validate", "--n", "5"], "validate", ["mujoco"]),
        (["validate", "--n", "5"], "validate", ["yourdfpy"]),
        (["validate", "--n", "5"], "validate", ["roboticstoolbox"]),
        (["self-motion", "--plot", "sm.png"], "plot", ["matplotlib"]),
        (["fk", "--panda"], "panda", ["dist:example-robot-data"]),
        (["view", "--panda", "--html", "x.html"], "panda", ["dist:example-robot-data"]),
    ],
)
def test_a_missing_extra_is_one_line_naming_it_before_any_work(argv, extra, blocked, tmp_path):
    result = _run([a if "." not in a else str(tmp_path / a) for a in argv], blocked)
    assert result.returncode == 2, result.stderr
    errors = _errors(result)
    assert len(errors) == 1, result.stderr
    assert f"pip install 'k1207[{extra}]'" in errors[0] and errors[0].startswith(f"k1207 {argv[0]}: error:")
    assert result.stdout == ""  # no work done: no table, no sweep, nothing written
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv",
    [
        ["fk"],
        ["fk", "--json"],
        ["ik", "--xyz", "0.5,0,0.3", "--rpy", "0,1.2,0", "--psi", "0.5"],
        ["self-motion", "--n", "7"],
        ["urdf"],
    ],
)
def test_the_core_commands_run_with_every_optional_dependency_blocked(argv):
    result = _run(argv, ALL_OPTIONAL, watch=ALL_OPTIONAL)
    assert result.returncode in (0, 1), result.stderr  # ik: 1 = no solution, still no import error
    assert "LOADED []" in result.stderr


def test_the_core_dependencies_are_pin_numpy_numba():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    names = {d.split(">")[0].split("=")[0].split("<")[0].strip() for d in project["dependencies"]}
    assert names == {"pin", "numpy", "numba"}
    extras = project["optional-dependencies"]
    assert {"viewer", "validate", "plot", "panda", "test", "all"} <= set(extras)
    for extra, modules in EXTRAS.items():  # the CLI's table of extras matches pyproject's
        listed = " ".join(extras[extra])
        for m in modules:
            assert {"PIL": "pillow"}.get(m, m.removeprefix("dist:")).replace("_", "-") in listed, (extra, m)
    everything = extras["all"][0]
    for extra in ("viewer", "validate", "plot", "panda", "test"):
        assert extra in everything


# -- no silent wait: the compile notice ---------------------------------------------------------


def test_the_cli_shows_the_compile_notice_and_nothing_else_at_info(capsys):
    from k1207.cli import _show_compile_notice

    _show_compile_notice()
    log = logging.getLogger("k1207.kernels")
    log.info("compiling kernels (first use on this machine, about 15 s)…")
    log.info("some other detail")
    err = capsys.readouterr().err
    assert err == "k1207: compiling kernels (first use on this machine, about 15 s)…\n"


def test_load_logs_when_the_kernel_cache_is_cold(monkeypatch, caplog, tmp_path):
    """kernels.load() says it compiles when a kernel's cache index is empty (stand-in kernels, no numba)."""
    from types import SimpleNamespace

    from k1207 import kernels

    class Kernel:  # what load() touches of a numba dispatcher
        def __init__(self, index: object) -> None:
            overloads = {"sig": "entry"} if Path(index).is_file() else {}  # numba: {} when missing or stale
            self._cache = SimpleNamespace(_cache_file=SimpleNamespace(_load_index=lambda: overloads))

        def compile(self, signature: str) -> None:
            pass

        def disable_compile(self) -> None:
            pass

    kernel = Kernel

    cached = tmp_path / "kernel.nbi"
    cached.write_text("")
    for files, cold in (([cached, cached], False), ([cached, tmp_path / "missing.nbi"], True)):
        monkeypatch.setattr(kernels, "_loaded", False)
        signatures = {kernel(k): ["sig"] for k in files}
        monkeypatch.setattr(kernels, "_signatures", lambda signatures=signatures: signatures)
        caplog.clear()
        with caplog.at_level(logging.INFO, logger="k1207"):
            kernels.load()
        said = [r for r in caplog.records if r.getMessage().startswith("compiling kernels")]
        assert bool(said) == cold
