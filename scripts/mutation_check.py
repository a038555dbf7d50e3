#!/usr/bin/env python
"""Mutation check: does the test suite catch small, plausible bugs?

Each mutation is one exact-text replacement in one file. For each, the repository is copied to a
temporary directory (src/, tests/, urdf/, pyproject.toml and the other files the tests read), the
bug is applied there, the committed URDF files are regenerated when the mutation changes the
geometry (as a developer would after editing Table 1, so that the test comparing them with the
generator does not catch the bug trivially), and pytest runs on the copy with
``PYTHONPATH=<copy>/src -x -q -p no:cacheprovider`` under a per-mutation timeout. The table
lists, per mutation, the first failing test or "SURVIVED".

Before anything runs, every ``old`` text must occur exactly once in its file: when the code
moves or changes, the script stops and names the mutations to update instead of testing nothing.

Run on demand (not in CI), from the repository root, with the project's environment:

    python scripts/mutation_check.py                 # every mutation, the default test selection
    python scripts/mutation_check.py --list          # the mutations
    python scripts/mutation_check.py --only psi-wrap-kernel ik-success-10tol
    python scripts/mutation_check.py --tests tests/test_ik.py tests/test_psi_range.py

The default selection is the whole suite except tests/test_viewer_browser.py (headless
Chromium, minutes, and blind to kinematics). Exit status 1 if a mutation survives.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COPIED = ("src", "tests", "urdf", "pyproject.toml", "README.md", "docs", "viz", "benchmarks", "scripts")
DEFAULT_TESTS = ("tests", "--ignore=tests/test_viewer_browser.py")
REGENERATE_URDF = (
    "from k1207.urdf import write_urdf; "
    "write_urdf('urdf/k1207.urdf'); write_urdf('urdf/k1207_zero_offset.urdf', zero_offset=True)"
)


@dataclass(frozen=True)
class Mutation:
    name: str
    file: str  # relative to the repository root
    old: str
    new: str
    description: str
    regenerate_urdf: bool = False  # the geometry changed: rewrite urdf/*.urdf in the copy


MUTATIONS: tuple[Mutation, ...] = (
    # -- sign flips ---------------------------------------------------------------------------------
    Mutation(
        "jpsi-eq20-sign-numpy",
        "src/k1207/elbow.py",
        "w_row = reference_row - wxp * (_dot(g.w_hat, g.e) / w_norm)[..., None]",
        "w_row = reference_row + wxp * (_dot(g.w_hat, g.e) / w_norm)[..., None]",
        "J^psi eq. 20: sign of the (w^T e/|w|) term flipped (numpy / Pinocchio path)",
    ),
    Mutation(
        "jpsi-eq20-sign-kernel",
        "src/k1207/fast.py",
        "G[3], G[4], G[5] = bx * f - ax * g, by * f - ay * g, bz * f - az * g",
        "G[3], G[4], G[5] = bx * f + ax * g, by * f + ay * g, bz * f + az * g",
        "J^psi eq. 20: the same sign flipped in the compiled kernel",
    ),
    Mutation(
        "jacobian-cross-kernel",
        "src/k1207/fast.py",
        "vx, vy, vz = zy * pz - zz * py, zz * px - zx * pz, zx * py - zy * px",
        "vx, vy, vz = zz * py - zy * pz, zz * px - zx * pz, zx * py - zy * px",
        "eq. 7: first component of z_i x (O_a - O_i) negated in the kernel Jacobian",
    ),
    Mutation(
        "jacobian-cross-reference",
        "src/k1207/dh.py",
        "J = np.concatenate((z, np.cross(z, lever)), axis=-1)",
        "J = np.concatenate((z, np.cross(lever, z)), axis=-1)",
        "eq. 7: reference Jacobian's cross product reversed (lever x z)",
    ),
    Mutation(
        "eq6-atan2-sign-kernel",
        "src/k1207/fast.py",
        "psi = np.arctan2(hx * cx + hy * cy + hz * cz, Vx * px + Vy * py + Vz * pz)",
        "psi = np.arctan2(-(hx * cx + hy * cy + hz * cz), Vx * px + Vy * py + Vz * pz)",
        "eq. 6: sine argument of atan2 negated in the kernel",
    ),
    Mutation(
        "eq6-atan2-sign-numpy",
        "src/k1207/elbow.py",
        "psi = np.arctan2(_dot(w_hat, _cross(np.broadcast_to(vertical, p.shape), p)), _dot(vertical, p))",
        "psi = np.arctan2(_dot(w_hat, _cross(p, np.broadcast_to(vertical, p.shape))), _dot(vertical, p))",
        "eq. 6: V x p reversed to p x V in the numpy path",
    ),
    Mutation(
        "eq8-point-shift-sign",
        "src/k1207/arm.py",
        "J[..., 3:, :] -= _skew(offset) @ J[..., :3, :]",
        "J[..., 3:, :] += _skew(offset) @ J[..., :3, :]",
        "eq. 8: velocity-point shift of the Pinocchio-path Jacobian with the wrong sign",
    ),
    # -- Table 1 ------------------------------------------------------------------------------------
    Mutation(
        "table1-swap-a1-a2",
        "src/k1207/dh.py",
        '_A_INCHES = {"a1": 4.850, "a2": -4.250,',
        '_A_INCHES = {"a1": -4.250, "a2": 4.850,',
        "Table 1: values of a1 and a2 swapped (urdf/ regenerated)",
        regenerate_urdf=True,
    ),
    Mutation(
        "table1-swap-twists-rows-4-5",
        "src/k1207/dh.py",
        'DHRow(4, -90.0, "a3", None),\n    DHRow(5, +90.0, "a4", "d5"),',
        'DHRow(4, +90.0, "a3", None),\n    DHRow(5, -90.0, "a4", "d5"),',
        "Table 1: twists of rows 4 and 5 swapped (urdf/ regenerated)",
        regenerate_urdf=True,
    ),
    Mutation(
        "table1-a5-sign",
        "src/k1207/dh.py",
        '"a5": -1.937, "a6": 1.937}',
        '"a5": 1.937, "a6": 1.937}',
        "Table 1: sign of a5 lost (urdf/ regenerated)",
        regenerate_urdf=True,
    ),
    Mutation(
        "inch-constant",
        "src/k1207/dh.py",
        "INCH = 0.0254  # metres per inch",
        "INCH = 0.02541  # metres per inch",
        "metres per inch 0.02541 instead of 0.0254 (urdf/ regenerated)",
        regenerate_urdf=True,
    ),
    # -- the psi range (-pi, pi] --------------------------------------------------------------------
    Mutation(
        "psi-wrap-kernel",
        "src/k1207/fast.py",
        "    if psi == -np.pi:\n        psi = np.pi\n",
        "",
        "kernel psi: atan2's -pi no longer reported as +pi",
    ),
    Mutation(
        "psi-wrap-numpy",
        "src/k1207/elbow.py",
        "    psi = _wrap_pi(psi)  # range (−π, π]\n",
        "",
        "numpy psi (Pinocchio path, state()): atan2's -pi no longer reported as +pi",
    ),
    Mutation(
        "psi-wrap-ik",
        "src/k1207/ik.py",
        "return math.pi if w == -math.pi else w",
        "return w",
        "IK wrap (task error, target psi): -pi no longer mapped to +pi",
    ),
    # -- IK success and the self-motion corrector ---------------------------------------------------
    Mutation(
        "ik-success-10tol",
        "src/k1207/ik.py",
        "ok = run is not None and run.q is not None and max(res) <= tol",
        "ok = run is not None and run.q is not None and max(res) <= 10 * tol",
        "solve_ik reports success up to 10 tol",
    ),
    Mutation(
        "ik-converged-10tol",
        "src/k1207/ik.py",
        "return bool(np.all(np.isfinite(e))) and max(_residuals(e)) <= tol",
        "return bool(np.all(np.isfinite(e))) and max(_residuals(e)) <= 10 * tol",
        "_converged (LM stop, seed loop, self-motion corrector) accepts 10 tol",
    ),
    Mutation(
        "self-motion-corrector-5tol",
        "src/k1207/ik.py",
        "        e = task_error(st, target, psi)\n        if _converged(e, tol):\n            return q, True",
        "        e = task_error(st, target, psi)\n        if _converged(e, 5 * tol):\n            return q, True",
        "self-motion corrector stops at 5 tol",
    ),
    # -- off-by-one frames and indices --------------------------------------------------------------
    Mutation(
        "elbow-link-index",
        "src/k1207/robot.py",
        'elbow="link_4",',
        'elbow="link_3",',
        "E = O_3 instead of O_4",
    ),
    Mutation(
        "point-velocity-off-by-one",
        "src/k1207/fast.py",
        "    if i > k:\n        return 0.0, 0.0, 0.0",
        "    if i > k + 1:\n        return 0.0, 0.0, 0.0",
        "kernel J_S/J_E/J_W (eqs. 17, 18): joint k+1 counted as moving O_k",
    ),
    Mutation(
        "sigma-min-augmented-index",
        "src/k1207/ik.py",
        "sigma_a = float(np.linalg.svd(_augmented(st), compute_uv=False)[-1])",
        "sigma_a = float(np.linalg.svd(_augmented(st), compute_uv=False)[-2])",
        "singularities: second-smallest singular value of J^A reported as sigma_min",
    ),
    Mutation(
        "margins-swapped",
        "src/k1207/fast_arm.py",
        "p_norm, vertical_margin, w_norm = m[..., 0][()], m[..., 1][()], m[..., 2][()]",
        "p_norm, vertical_margin, w_norm = m[..., 0][()], m[..., 2][()], m[..., 1][()]",
        "fast margins: vertical_margin and w_norm swapped",
    ),
    # -- batch paths --------------------------------------------------------------------------------
    Mutation(
        "batch-row-0-kernel",
        "src/k1207/fast.py",
        "_chain(prm, C[n - start], S[n - start], F)",
        "_chain(prm, C[0], S[0], F)",
        "batch kernel evaluates row 0 of each block for every row",
    ),
    Mutation(
        "batch-row-0-pinocchio",
        "src/k1207/arm.py",
        "rows = [self._evaluate(qi) for qi in Q]",
        "rows = [self._evaluate(Q[0]) for qi in Q]",
        "Pinocchio-path state(): row 0 for every row",
    ),
)


def check_mutations(mutations: tuple[Mutation, ...]) -> None:
    """Stop with a clear error unless every ``old`` occurs exactly once in its file (and names are unique)."""
    problems = []
    names = [m.name for m in mutations]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"mutation name {name!r} is used twice")
    for m in mutations:
        path = REPO / m.file
        if not path.is_file():
            problems.append(f"{m.name}: {m.file} does not exist (moved?)")
            continue
        count = path.read_text(encoding="utf-8").count(m.old)
        if count != 1:
            where = "not found" if count == 0 else f"found {count} times"
            problems.append(f"{m.name}: old text {where} in {m.file} (must occur exactly once): {m.old!r}")
        if m.old == m.new:
            problems.append(f"{m.name}: old and new text are the same")
    if problems:
        sys.exit("mutation_check: the mutation list is out of date with the code:\n  " + "\n  ".join(problems))


def make_copy(dest: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache", ".hypothesis", "*.egg-info")
    for entry in COPIED:
        src = REPO / entry
        if src.is_dir():
            shutil.copytree(src, dest / entry, ignore=ignore)
        elif src.is_file():
            shutil.copy2(src, dest / entry)


def _env(copy: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(copy / "src")
    env.pop("PYTEST_ADDOPTS", None)
    return env


def run_tests(copy: Path, tests: list[str], timeout: float) -> tuple[str, float]:
    """pytest on the copy: ("passed" | "timeout" | the first failing test and the counts, seconds)."""
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--hypothesis-seed=0", *tests]
    start = time.monotonic()
    try:
        proc = subprocess.run(cmd, cwd=copy, env=_env(copy), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.monotonic() - start
    seconds = time.monotonic() - start
    if proc.returncode == 0:
        return "passed", seconds
    out = proc.stdout + proc.stderr
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", out, re.M)
    counts = re.findall(r"^=*\s*(\d+ (?:failed|error).*?)\s*(?:in [\d.]+s)", out, re.M)
    head = failed[0] if failed else f"pytest exit {proc.returncode}: " + " | ".join(out.strip().splitlines()[-3:])
    return head + (f"  [{counts[-1].strip(' ,')}]" if counts else ""), seconds


def apply(copy: Path, m: Mutation) -> None:
    path = copy / m.file
    text = path.read_text(encoding="utf-8")
    assert text.count(m.old) == 1, m.name  # checked on the repository already
    path.write_text(text.replace(m.old, m.new), encoding="utf-8")
    if m.regenerate_urdf:
        subprocess.run(
            [sys.executable, "-c", REGENERATE_URDF], cwd=copy, env=_env(copy), check=True, capture_output=True
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--list", action="store_true", help="print the mutations and exit")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="run only these mutations")
    parser.add_argument("--tests", nargs="+", metavar="PATH", help="pytest arguments (default: the suite)")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per mutation (default 600)")
    parser.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    args = parser.parse_args(argv)

    check_mutations(MUTATIONS)
    selected = [m for m in MUTATIONS if not args.only or m.name in args.only]
    unknown = set(args.only or ()) - {m.name for m in MUTATIONS}
    if unknown:
        sys.exit(f"mutation_check: unknown mutation(s) {sorted(unknown)}; see --list")
    if args.list:
        for m in selected:
            print(f"{m.name:30} {m.file:24} {m.description}")
        return 0
    tests = list(args.tests or DEFAULT_TESTS)
    print(f"pytest {' '.join(tests)} on a copy of {REPO}, -x, timeout {args.timeout:g} s per mutation\n")

    if not args.no_baseline:
        with tempfile.TemporaryDirectory(prefix="k1207-mutation-") as tmp:
            make_copy(Path(tmp))
            result, seconds = run_tests(Path(tmp), tests, args.timeout)
        print(f"baseline (no mutation): {result} in {seconds:.0f} s")
        if result != "passed":
            print("mutation_check: the unmutated suite does not pass; fix it first", file=sys.stderr)
            return 2

    rows = []
    for m in selected:
        with tempfile.TemporaryDirectory(prefix="k1207-mutation-") as tmp:
            make_copy(Path(tmp))
            apply(Path(tmp), m)
            result, seconds = run_tests(Path(tmp), tests, args.timeout)
        verdict = "SURVIVED" if result == "passed" else ("killed (timeout)" if result == "timeout" else result)
        rows.append((m, verdict, seconds))
        print(f"{m.name:30} {seconds:5.0f} s  {verdict}", flush=True)

    survivors = [m for m, verdict, _ in rows if verdict == "SURVIVED"]
    print("\n| mutation | file | description | first failing test (or SURVIVED) |")
    print("|---|---|---|---|")
    for m, verdict, _ in rows:
        print(f"| {m.name} | {m.file} | {m.description} | {verdict} |")
    print(f"\n{len(rows) - len(survivors)} of {len(rows)} mutations killed, {len(survivors)} survived")
    return 1 if survivors else 0


if __name__ == "__main__":
    raise SystemExit(main())
