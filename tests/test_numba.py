"""The compiled kernels' cache: no locator (read-only install) and corrupt entries fall back with one warning."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

import k1207
from k1207 import K1207

_ENV = {**os.environ, "PYTHONPATH": str(Path(k1207.__file__).parents[1])}


def _run(code: str) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-W", "always", "-c", code]
    return subprocess.run(command, capture_output=True, text=True, env=_ENV, timeout=600)


def test_no_cache_locator_compiles_in_memory_with_one_warning():
    """As on a read-only install without NUMBA_CACHE_DIR: numba refuses cache=True at decoration
    ("no locator available"); our decorators compile in memory instead, and say so once."""
    code = (
        "import numba.core.caching as c\n"
        "for cls in c.CacheImpl._locator_classes:\n"
        "    cls.from_function = classmethod(lambda cls, f, p: None)\n"
        "from k1207._numba import jit\n"
        "@jit\n"
        "def twice(x):\n"
        "    return 2.0 * x\n"
        "@jit\n"
        "def thrice(x):\n"
        "    return 3.0 * x\n"
        "print(twice(1.5), thrice(1.0))\n"
    )
    out = _run(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["3.0", "3.0"]
    assert out.stderr.count("cannot cache the compiled kernels") == 1 and "NUMBA_CACHE_DIR" in out.stderr


def test_a_corrupt_cache_entry_is_rewritten_with_one_warning():
    """A damaged cache file once raised UnpicklingError from K1207(); now: one warning, right numbers, repaired."""
    from k1207.sew import _formula

    K1207(backend="pinocchio").elbow_jacobian(np.full(7, 0.3))  # the kernel and its cache entry exist
    entries = sorted(Path(_formula.__file__).parent.glob("__pycache__/_formula.psi_jacobian_rows-*.nbc"))
    if not entries:  # a read-only checkout keeps no cache: nothing to corrupt
        return
    for entry in entries:
        entry.write_bytes(b"\x00garbage" * 10)
    code = (
        "from k1207 import K1207; import numpy as np; "
        "print(repr(K1207(backend='pinocchio').elbow_jacobian(np.full(7, 0.3))[1]))"
    )
    first, second = _run(code), _run(code)
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    expected = repr(K1207(backend="pinocchio").elbow_jacobian(np.full(7, 0.3))[1])
    assert first.stdout.strip() == second.stdout.strip() == expected
    assert "could not be loaded" in first.stderr and "could not be loaded" not in second.stderr


def test_an_edit_to_any_inlined_source_clears_the_cache(tmp_path, monkeypatch):
    """numba keys a cache entry on its own file only; our digest covers every inlined source, and
    tolerates a listed source that does not exist (a package split into modules later)."""
    from k1207 import _numba

    (tmp_path / "sew").mkdir()
    (tmp_path / "sew" / "formula.py").write_text("x = 1\n")
    cache = tmp_path / "sew" / "__pycache__"
    cache.mkdir()
    (cache / "formula.f-1.py311.nbi").write_text("index")
    monkeypatch.setattr(_numba, "_PACKAGE", tmp_path)
    monkeypatch.setattr(_numba, "_SOURCES", ("sew", "missing"))
    _numba._drop_stale_cache()  # first time: no stamp, the entries go
    assert not (cache / "formula.f-1.py311.nbi").exists()
    (cache / "formula.f-1.py311.nbi").write_text("index")
    _numba._drop_stale_cache()  # unchanged sources: kept
    assert (cache / "formula.f-1.py311.nbi").exists()
    (tmp_path / "sew" / "formula.py").write_text("x = 2\n")
    _numba._drop_stale_cache()  # an edit: cleared
    assert not (cache / "formula.f-1.py311.nbi").exists()


def _module_imports(path: Path, package: Path) -> set[Path]:
    """Our modules that ``path`` imports at module level (imports for type checking only left out)."""
    import ast

    tree = ast.parse(path.read_text())
    here = path.parent.relative_to(package).parts
    found: set[Path] = set()
    for node in tree.body:
        if not isinstance(node, ast.ImportFrom):
            continue  # `import x` of ours is never used; `if TYPE_CHECKING:` blocks are not executed
        if node.level:
            parts = [*here[: len(here) - node.level + 1], *(node.module or "").split(".")]
        elif node.module and node.module.split(".")[0] == "k1207":
            parts = node.module.split(".")[1:]
        else:
            continue
        target = package.joinpath(*[p for p in parts if p])
        if target.is_dir():
            found.add(target / "__init__.py")
            found.update(target / f"{a.name}.py" for a in node.names if (target / f"{a.name}.py").is_file())
        elif target.with_suffix(".py").is_file():
            found.add(target.with_suffix(".py"))
    return found


def test_the_cache_digest_covers_every_compiled_module_and_what_it_imports():
    """A compiled kernel freezes what it inlines and the constants it reads from our other modules: each
    such module must be in the digest's sources, or an edit to it would keep a stale kernel."""
    from k1207 import _numba

    package = _numba._PACKAGE
    compiled = {
        f
        for f in package.rglob("*.py")
        if f != package / "_numba.py" and re.search(r"^from (numba|\.+_numba) import", f.read_text(), re.M)
    }
    assert package / "ik" / "compiled.py" in compiled and package / "solutions" / "_trace.py" in compiled
    closure, todo = set(compiled), list(compiled)
    while todo:
        for f in _module_imports(todo.pop(), package):
            if f not in closure:
                closure.add(f)
                todo.append(f)
    listed = [package / name for name in _numba._SOURCES]
    uncovered = sorted(
        str(f.relative_to(package)) for f in closure if not any(f == s or s in f.parents for s in listed)
    )
    assert not uncovered, f"compiled code is built from {uncovered}, missing from k1207._numba._SOURCES"
    assert package / "ik" / "native.py" not in closure  # the Python around the kernels: editing it recompiles nothing
