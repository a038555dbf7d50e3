#!/usr/bin/env python
"""Mutation check: does the test suite catch small, plausible bugs?

Each mutation is one exact-text replacement in one file. For each, the repository is copied to a
temporary directory (src/, tests/, urdf/, pyproject.toml and the other files the tests read), the
bug is applied there, the committed URDF files are regenerated when the mutation changes the
geometry (as a developer would after editing Table 1, so that the test comparing them with the
generator does not catch the bug trivially), and pytest runs on the copy with
``PYTHONPATH=<copy>/src -x -q -p no:cacheprovider`` under a per-mutation timeout. The copy has no
numba cache, so every run compiles the kernels it uses afresh (a stale cache cannot hide a bug).
The table lists, per mutation, the first failing test or "SURVIVED".

Before anything runs, every ``old`` text must occur exactly once in its file: when the code
moves or changes, the script stops and names the mutations to update instead of testing nothing.

Each mutation names the test files that exercise the code it breaks (``Mutation.tests``, the
most specific first; ``--list`` prints them): by default each runs only those, with -x, to keep
a run short on a shared machine (about a minute per killed mutation). ``--full`` runs the whole
suite (DEFAULT_TESTS) for every mutation instead; ``--tests`` a given selection. The baseline run
(no mutation) uses the union of the selections.

Run on demand (not in CI), from the repository root, with the project's environment:

    python scripts/mutation_check.py                 # every mutation, each on its own test selection
    python scripts/mutation_check.py --list          # the mutations and their selections
    python scripts/mutation_check.py --only psi-wrap-formula ik-success-10tol
    python scripts/mutation_check.py --full          # the whole suite for each (slow)
    python scripts/mutation_check.py --tests tests/test_ik.py tests/test_psi_range.py

DEFAULT_TESTS is the whole suite except tests/test_viewer_browser.py (headless Chromium,
minutes, and blind to kinematics). Exit status 1 if a mutation survives.

Last run: 2026-12-16 (branch mut17), each mutation on its own selection, -x, --hypothesis-seed=0,
no baseline in the same session (the unmutated selections pass; the new test files checked on
their own). 28 of 28 killed, 0 survived. A former mutation, self-motion-corrector-5tol, was
equivalent on the new continuation (rows come from regula falsi on the path and stayed bit-identical
with the corrector stopping at 5 tol) and was replaced by fold-bisection-loose (killed by
tests/test_continuation.py). Run in pieces on a shared machine: the 22
mutations outside k1207.ik and k1207.angles on main c075042 with this branch's tests (that code
unchanged since); jacobian-cross-reference again with tests/test_dh_jacobian_fd.py; the six in
k1207.ik / k1207.angles on main 53ded43; fold-bisection-loose on main after it.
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


# per-mutation test selections (files that exercise the mutated code; -x stops at the first failure)
T_SEW = ("tests/test_sew.py", "tests/test_elbow.py", "tests/test_paper_equations.py")
T_KERNEL = ("tests/test_kernels.py", "tests/test_paper_equations.py", "tests/test_arms.py")
T_TABLE1 = ("tests/test_fk_by_hand.py", "tests/test_dh.py", "tests/test_urdf.py")
T_PSI_RANGE = ("tests/test_psi_range.py", "tests/test_sew.py")
T_IK = ("tests/test_ik_success.py", "tests/test_ik.py", "tests/test_ik_compiled.py")
T_SELF_MOTION = ("tests/test_self_motion_accuracy.py", "tests/test_continuation.py", "tests/test_ik.py")
T_PINOCCHIO = ("tests/test_pinocchio_paths.py", "tests/test_evaluators.py")


@dataclass(frozen=True)
class Mutation:
    name: str
    file: str  # relative to the repository root
    old: str
    new: str
    description: str
    tests: tuple[str, ...]  # the default pytest selection for this mutation (--tests overrides, --full: the suite)
    regenerate_urdf: bool = False  # the geometry changed: rewrite urdf/*.urdf in the copy


MUTATIONS: tuple[Mutation, ...] = (
    # -- sign flips ---------------------------------------------------------------------------------
    Mutation(
        "jpsi-eq20-sign",
        "src/k1207/sew/_formula.py",
        "_put(G, G_ROW_W, r0 - a0 * g, r1 - a1 * g, r2 - a2 * g)",
        "_put(G, G_ROW_W, r0 + a0 * g, r1 + a1 * g, r2 + a2 * g)",
        "J^psi eq. 20: sign of the (w^T e/|w|) term flipped (the one formula of every path)",
        T_SEW,
    ),
    Mutation(
        "jpsi-eq20-reference-row-sign",
        "src/k1207/sew/conventional.py",
        "return l0, l1, l2, V0, V1, V2, margin, f * r0, f * r1, f * r2",
        "return l0, l1, l2, V0, V1, V2, margin, -f * r0, -f * r1, -f * r2",
        "J^psi eq. 20: sign of the conventional (V^T w/|l|)(w_hat x l_hat) row flipped",
        T_SEW,
    ),
    Mutation(
        "stereographic-row-sign",
        "src/k1207/sew/stereographic.py",
        "        (along_x * u0 + along_y * y0) / scale,\n"
        "        (along_x * u1 + along_y * y1) / scale,\n"
        "        (along_x * u2 + along_y * y2) / scale,",
        "        (along_x * u0 - along_y * y0) / scale,\n"
        "        (along_x * u1 - along_y * y1) / scale,\n"
        "        (along_x * u2 - along_y * y2) / scale,",
        "stereographic J^psi row for w-dot: sign of the (w^T e_r)(w_hat x x_hat) term flipped",
        ("tests/test_sew.py", "tests/test_arms.py"),
    ),
    Mutation(
        "jacobian-cross-kernel",
        "src/k1207/kernels/_chain.py",
        "vx, vy, vz = cross(zx, zy, zz, px - F[i, 3, 0], py - F[i, 3, 1], pz - F[i, 3, 2])",
        "vx, vy, vz = cross(px - F[i, 3, 0], py - F[i, 3, 1], pz - F[i, 3, 2], zx, zy, zz)",
        "eq. 7: kernel Jacobian's cross product reversed ((O_a - O_i) x z_i)",
        T_KERNEL,
    ),
    Mutation(
        "jacobian-cross-reference",
        "src/k1207/dh.py",
        "J = np.concatenate((z, np.cross(z, lever)), axis=-1)",
        "J = np.concatenate((z, np.cross(lever, z)), axis=-1)",
        "eq. 7: reference Jacobian's cross product reversed (lever x z)",
        ("tests/test_dh_jacobian_fd.py", "tests/test_dh.py", "tests/test_kernels.py"),
    ),
    Mutation(
        "eq6-atan2-sign",
        "src/k1207/sew/_formula.py",
        "psi = np.arctan2(dot(h0, h1, h2, c0, c1, c2), dot(u0, u1, u2, p0, p1, p2))",
        "psi = np.arctan2(-dot(h0, h1, h2, c0, c1, c2), dot(u0, u1, u2, p0, p1, p2))",
        "eq. 6: sine argument of atan2 negated (the one formula of every path)",
        T_SEW,
    ),
    Mutation(
        "eq8-point-shift-sign",
        "src/k1207/spatial.py",
        "out[..., 3:, :] += np.cross(omega, offset[..., :, None], axisa=-2, axisb=-2, axisc=-2)",
        "out[..., 3:, :] -= np.cross(omega, offset[..., :, None], axisa=-2, axisb=-2, axisc=-2)",
        "eq. 8: velocity-point shift of the Pinocchio-path Jacobian with the wrong sign",
        T_PINOCCHIO,
    ),
    # -- Table 1 ------------------------------------------------------------------------------------
    Mutation(
        "table1-swap-a1-a2",
        "src/k1207/dh.py",
        '_A_INCHES = {"a1": 4.850, "a2": -4.250,',
        '_A_INCHES = {"a1": -4.250, "a2": 4.850,',
        "Table 1: values of a1 and a2 swapped (urdf/ regenerated)",
        T_TABLE1,
        regenerate_urdf=True,
    ),
    Mutation(
        "table1-swap-twists-rows-4-5",
        "src/k1207/dh.py",
        'DHRow(4, -90.0, "a3", None),\n    DHRow(5, +90.0, "a4", "d5"),',
        'DHRow(4, +90.0, "a3", None),\n    DHRow(5, -90.0, "a4", "d5"),',
        "Table 1: twists of rows 4 and 5 swapped (urdf/ regenerated)",
        T_TABLE1,
        regenerate_urdf=True,
    ),
    Mutation(
        "table1-a5-sign",
        "src/k1207/dh.py",
        '"a5": -1.937, "a6": 1.937}',
        '"a5": 1.937, "a6": 1.937}',
        "Table 1: sign of a5 lost (urdf/ regenerated)",
        T_TABLE1,
        regenerate_urdf=True,
    ),
    Mutation(
        "inch-constant",
        "src/k1207/dh.py",
        "INCH = 0.0254  # metres per inch",
        "INCH = 0.02541  # metres per inch",
        "metres per inch 0.02541 instead of 0.0254 (urdf/ regenerated)",
        T_TABLE1,
        regenerate_urdf=True,
    ),
    # -- the psi range (-pi, pi] --------------------------------------------------------------------
    Mutation(
        "psi-wrap-formula",
        "src/k1207/sew/_formula.py",
        "    if psi == -np.pi:\n        psi = np.pi  # the range is (−π, π]\n",
        "",
        "psi (every path: kernels, Pinocchio, viewer): atan2's -pi no longer reported as +pi",
        T_PSI_RANGE,
    ),
    Mutation(
        "psi-wrap-ik",
        "src/k1207/angles.py",
        "return math.pi if w == -math.pi else w",
        "return w",
        "angles.wrap (Python IK task error, self-motion): -pi no longer mapped to +pi",
        ("tests/test_psi_range.py", "tests/test_ik.py"),
    ),
    Mutation(
        "psi-wrap-ik-compiled",
        "src/k1207/angles.py",
        "w = a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))  # [−π, π)",
        "w = a  # [−π, π)",
        "angles.wrap_angle (compiled IK and control task error) dropped: psi_t - psi not taken into (-pi, pi]",
        ("tests/test_ik_compiled_wrap.py", "tests/test_psi_range.py", "tests/test_ik_compiled.py"),
    ),
    Mutation(
        "psi-reduce-target",
        "src/k1207/angles.py",
        "    if w <= -math.pi:\n        return w + _C1 if w < -math.pi else math.pi",
        "    if w < -math.pi:\n        return w + _C1 if w < -math.pi else math.pi",
        "angles.reduce_angle (IK target psi): a residue of exactly -pi no longer reported as +pi",
        ("tests/test_psi_range.py", "tests/test_ik.py"),
    ),
    # -- IK success and the self-motion corrector ---------------------------------------------------
    Mutation(
        "ik-success-10tol",
        "src/k1207/ik/solve.py",
        "ok = run is not None and run.q is not None and max(res) <= tol",
        "ok = run is not None and run.q is not None and max(res) <= 10 * tol",
        "Python solve_ik reports success up to 10 tol",
        T_IK,
    ),
    Mutation(
        "ik-success-10tol-compiled",
        "src/k1207/ik/native.py",
        "ok = res[5] == 0 and ori <= tol and pos <= tol and dpsi <= tol",
        "ok = ori <= 10 * tol and pos <= 10 * tol and dpsi <= 10 * tol",
        "compiled IK (k1207.ik.solve) reports success for any run within 10 tol",
        ("tests/test_ik_success_compiled.py",) + T_IK,
    ),
    Mutation(
        "ik-converged-10tol",
        "src/k1207/ik/task.py",
        "return bool(np.all(np.isfinite(e))) and max(residuals(e)) <= tol",
        "return bool(np.all(np.isfinite(e))) and max(residuals(e)) <= 10 * tol",
        "converged() (Python LM stop, seed loop, self-motion corrector) accepts 10 tol",
        T_IK + ("tests/test_self_motion_accuracy.py",),
    ),
    Mutation(
        "fold-bisection-loose",
        "src/k1207/ik/continuation.py",
        "FOLD_TOL = 1e-10  # rad",
        "FOLD_TOL = 1e-4  # rad",
        "folds of psi bisected only to 1e-4 instead of 1e-10",
        ("tests/test_continuation.py",),
    ),
    # -- off-by-one frames and indices --------------------------------------------------------------
    Mutation(
        "elbow-link-index",
        "src/k1207/robot.py",
        'elbow="link_4",',
        'elbow="link_3",',
        "E = O_3 instead of O_4",
        T_SEW + ("tests/test_robot.py",),
    ),
    Mutation(
        "point-velocity-off-by-one",
        "src/k1207/kernels/_chain.py",
        "cS, cE, cW = i <= kS, i <= kE, i <= kW",
        "cS, cE, cW = i <= kS + 1, i <= kE + 1, i <= kW + 1",
        "kernel J_S/J_E/J_W in J^psi (eqs. 17, 18): joint k+1 counted as moving O_k",
        T_KERNEL,
    ),
    Mutation(
        "jacobian-axis-index",
        "src/k1207/kernels/_chain.py",
        "zx, zy, zz = F[i, 2, 0], F[i, 2, 1], F[i, 2, 2]",
        "zx, zy, zz = F[i - 1, 2, 0], F[i - 1, 2, 1], F[i - 1, 2, 2]",
        "kernel Jacobian (eq. 7): the axis of the previous joint frame used for joint i",
        T_KERNEL,
    ),
    Mutation(
        "sigma-min-augmented-index",
        "src/k1207/ik/singularity.py",
        "sigma_a = float(np.linalg.svd(augmented(st), compute_uv=False)[-1])",
        "sigma_a = float(np.linalg.svd(augmented(st), compute_uv=False)[-2])",
        "singularities: second-smallest singular value of J^A reported as sigma_min",
        ("tests/test_pinocchio_paths.py", "tests/test_ik.py"),
    ),
    Mutation(
        "margins-swapped",
        "src/k1207/sew/_formula.py",
        "G[G_PSI], G[G_P_NORM], G[G_MARGIN], G[G_W_NORM] = psi, p_norm, margin, w_norm",
        "G[G_PSI], G[G_P_NORM], G[G_MARGIN], G[G_W_NORM] = psi, p_norm, w_norm, margin",
        "margins: the convention's margin and w_norm swapped",
        T_SEW + ("tests/test_pinocchio_paths.py",),
    ),
    # -- batch paths --------------------------------------------------------------------------------
    Mutation(
        "batch-row-0-kernel",
        "src/k1207/kernels/_api.py",
        "joint_frames(chain, C[n - start], S[n - start], F)",
        "joint_frames(chain, C[0], S[0], F)",
        "batch kernel evaluates row 0 of each block for every row",
        T_KERNEL,
    ),
    Mutation(
        "batch-row-0-pinocchio",
        "src/k1207/evaluators/pinocchio.py",
        "rows = [self._evaluate(qi) for qi in np.atleast_2d(Q)]",
        "rows = [self._evaluate(np.atleast_2d(Q)[0]) for qi in np.atleast_2d(Q)]",
        "Pinocchio-path state(): row 0 for every row",
        T_PINOCCHIO,
    ),
    # -- the chain data the kernels evaluate --------------------------------------------------------
    Mutation(
        "signed-permutation-sign",
        "src/k1207/kernels/_chain.py",
        "m0, m1, m2 = s0 * F[i - 1, k0, j], s1 * F[i - 1, k1, j], s2 * F[i - 1, k2, j]",
        "m0, m1, m2 = s0 * F[i - 1, k0, j], s1 * F[i - 1, k1, j], -s2 * F[i - 1, k2, j]",
        "joint frames' signed-permutation shortcut (Table 1's 90-degree twists): third column's sign flipped",
        T_KERNEL,
    ),
    Mutation(
        "chain-axis-align",
        "src/k1207/chain.py",
        "P[:3, 3] = align[j - 1].T @ M[:3, 3]",
        "P[:3, 3] = M[:3, 3]",
        "chain: a joint's offset not re-expressed in the previous joint's axis-aligned frame",
        ("tests/test_arms.py", "tests/test_kernels.py"),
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
    parser.add_argument("--tests", nargs="+", metavar="PATH", help="pytest arguments for every mutation")
    parser.add_argument("--full", action="store_true", help="the whole suite (DEFAULT_TESTS) for every mutation")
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
            print(f"{m.name:30} {m.file:34} {m.description}\n{'':30} tests: {' '.join(m.tests)}")
        return 0

    def selection(m: Mutation) -> list[str]:
        return list(args.tests or (DEFAULT_TESTS if args.full else m.tests))

    union = list(args.tests or (DEFAULT_TESTS if args.full else dict.fromkeys(t for m in selected for t in m.tests)))
    print(f"pytest -x on a copy of {REPO}, timeout {args.timeout:g} s per mutation\n")

    if not args.no_baseline:
        with tempfile.TemporaryDirectory(prefix="k1207-mutation-") as tmp:
            make_copy(Path(tmp))
            result, seconds = run_tests(Path(tmp), union, args.timeout)
        print(f"baseline (no mutation, {' '.join(union)}): {result} in {seconds:.0f} s")
        if result != "passed":
            print("mutation_check: the unmutated suite does not pass; fix it first", file=sys.stderr)
            return 2

    rows = []
    for m in selected:
        with tempfile.TemporaryDirectory(prefix="k1207-mutation-") as tmp:
            make_copy(Path(tmp))
            apply(Path(tmp), m)
            result, seconds = run_tests(Path(tmp), selection(m), args.timeout)
        verdict = "SURVIVED" if result == "passed" else ("killed (timeout)" if result == "timeout" else result)
        rows.append((m, verdict, seconds))
        print(f"{m.name:30} {seconds:5.0f} s  {verdict}", flush=True)

    survivors = [m for m, verdict, _ in rows if verdict == "SURVIVED"]
    print("\n| mutation | file | description | tests run | first failing test (or SURVIVED) |")
    print("|---|---|---|---|---|")
    for m, verdict, _ in rows:
        shown = " ".join(Path(t).name for t in selection(m))
        print(f"| {m.name} | {m.file} | {m.description} | {shown} | {verdict} |")
    print(f"\n{len(rows) - len(survivors)} of {len(rows)} mutations killed, {len(survivors)} survived")
    return 1 if survivors else 0


if __name__ == "__main__":
    raise SystemExit(main())
