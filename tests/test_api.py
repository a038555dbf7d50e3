"""The public API: every module's ``__all__`` is complete and true, and the package exports what the README uses."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import subprocess
import sys

import pytest

import k1207

MODULES = sorted(
    m.name.removeprefix("k1207.") for m in pkgutil.walk_packages(k1207.__path__, "k1207.") if m.name != "k1207.__main__"
)


@pytest.mark.parametrize("name", MODULES)
def test_all_lists_every_public_function_and_class_of_the_module(name):
    module = importlib.import_module(f"k1207.{name}")
    assert hasattr(module, "__all__"), f"k1207.{name} has no __all__"
    assert [n for n in module.__all__ if not hasattr(module, n)] == []
    defined_here = [
        n
        for n, obj in vars(module).items()
        if not n.startswith("_")
        and (inspect.isfunction(obj) or inspect.isclass(obj))
        and obj.__module__ == module.__name__
    ]
    assert [n for n in defined_here if n not in module.__all__] == []


def test_package_exports():
    assert [n for n in k1207.__all__ if not hasattr(k1207, n)] == []
    from k1207 import exceptions

    assert set(exceptions.__all__) <= set(k1207.__all__)  # every error class at the top
    for name in ("IKResult", "SingularityReport", "SelfMotionSweep", "SEWArm", "K1207", "ConventionalSEW"):
        assert name in k1207.__all__, name
    assert callable(k1207.SEWArm.from_urdf)


def test_submodules_named_in_the_readme_are_attributes_after_import_k1207():
    """``import k1207`` then ``k1207.ik.solve_ik``, ``k1207.arms.panda``, ``k1207.closed_form.j07`` (README)."""
    code = (
        "import k1207, sys; "
        "k1207.ik.solve_ik, k1207.ik.self_motion, k1207.arms.panda, k1207.arms.panda_urdf_path, "
        "k1207.closed_form.j07, k1207.dh.reference_jacobian, k1207.elbow.elbow_geometry, k1207.sew.make_sew; "
        "assert 'meshcat' not in sys.modules and 'pinocchio.visualize' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
