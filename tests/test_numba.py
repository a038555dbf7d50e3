"""The compiled kernels' cache: no locator (read-only install) and corrupt entries fall back with one warning."""

from __future__ import annotations

import os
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
