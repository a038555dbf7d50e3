"""The README and docs/ cannot rot: every ```python block runs, every ``k1207 <subcommand> --option`` shown exists.

Each Python block runs in a fresh namespace (every example stands on its own). A block may opt out
only with a line ``# not run by tests: <reason>`` (e.g. it starts a live server); it is still
compiled, and every call in it to something it imports (or to a method of an object made by one) is
bound to the callee's signature, so a renamed keyword still fails. A line ``name = …  # (a, b, …)``
promises a shape, which is checked after the block ran.
"""

from __future__ import annotations

import ast
import inspect
import re
import shlex
from importlib import metadata

import numpy as np
import pytest

from k1207.cli import build_parser, main

from .conftest import REPO
from .helpers import PANDA_MISSING, missing_extra

README = (REPO / "README.md").read_text(encoding="utf-8")
# the README and every page of docs/, by their path in the repository
PAGES = {"README.md": README} | {
    f"docs/{p.name}": p.read_text(encoding="utf-8") for p in sorted((REPO / "docs").glob("*.md"))
}
SKIP_MARKER = "# not run by tests:"


def _blocks(language: str) -> list[tuple[str, str]]:
    """("page:first line", text) of every fenced block of ``language`` in the README and docs/."""
    found = []
    for page, text in PAGES.items():
        for match in re.finditer(rf"^```{language}\n(.*?)^```", text, re.S | re.M):
            found.append((f"{page}:{text.count(chr(10), 0, match.start()) + 2}", match.group(1)))
    return found


PYTHON = _blocks("python")
SHAPE_PROMISE = re.compile(r"^(\w+) = .*#\s*(\(\d+(?:, \d+)*,?\))", re.M)


def _has_panda() -> bool:
    try:
        metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return False
    return True


def test_the_readme_has_python_examples():
    assert len(PYTHON) >= 5


@pytest.mark.parametrize(("line", "code"), PYTHON, ids=[line for line, _ in PYTHON])
def test_python_block_runs(line, code, monkeypatch, tmp_path):
    compiled = compile(code, line, "exec")
    if SKIP_MARKER in code:
        checked = _check_call_signatures(code)
        reason = code.split(SKIP_MARKER, 1)[1].splitlines()[0].strip()
        pytest.skip(f"{line} not run ({reason}); {checked} calls checked against their signatures")
    if "k1207.arms" in code and not _has_panda():
        missing_extra(PANDA_MISSING)
    monkeypatch.chdir(tmp_path)  # anything a block writes lands here
    namespace: dict = {"__name__": "__readme__"}
    exec(compiled, namespace)
    for name, shape in SHAPE_PROMISE.findall(code):
        assert np.shape(namespace[name]) == eval(shape), f"{line}: {name} is not {shape}"


def _callee(func: ast.expr, namespace: dict, made_by: dict) -> tuple[object, bool] | None:
    """What ``func`` names (and whether it is an unbound method needing self), or None if unknown."""
    if isinstance(func, ast.Name):
        return (namespace[func.id], False) if func.id in namespace else None
    if isinstance(func, ast.Attribute):
        if isinstance(func.value, ast.Name) and func.value.id in made_by:
            return getattr(made_by[func.value.id], func.attr), True  # a method of an object the block made
        owner = _callee(func.value, namespace, made_by)
        return (getattr(owner[0], func.attr), False) if owner and not owner[1] else None
    return None


def _check_call_signatures(code: str) -> int:
    """Bind every resolvable call of a block that is not run to its callee's signature; return how many."""
    tree = ast.parse(code)
    namespace: dict = {}
    imports = [node for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))]
    exec(compile(ast.Module(body=imports, type_ignores=[]), "README imports", "exec"), namespace)
    made_by: dict = {}  # variable -> class of the object assigned to it
    checked = 0
    for statement in tree.body:
        for node in ast.walk(statement):
            if not isinstance(node, ast.Call) or (found := _callee(node.func, namespace, made_by)) is None:
                continue
            target, unbound = found
            args = [None] * (len(node.args) + unbound)
            inspect.signature(target).bind_partial(*args, **{k.arg: None for k in node.keywords if k.arg})
            checked += 1
        if isinstance(statement, ast.Assign) and isinstance(statement.value, ast.Call):
            found = _callee(statement.value.func, namespace, made_by)
            made = found and (found[0] if inspect.isclass(found[0]) else getattr(found[0], "__self__", None))
            if inspect.isclass(made):
                made_by.update({t.id: made for t in statement.targets if isinstance(t, ast.Name)})
    return checked


def test_skipped_blocks_are_few():
    """Opting out is for what needs a live server or a file only the reader has."""
    assert sum(SKIP_MARKER in code for _, code in PYTHON) <= 2


# -- shell commands ---------------------------------------------------------------------------------


def _commands() -> list[str]:
    """Every ``k1207 …`` command line in ```bash blocks and in inline code spans."""
    lines = [ln.split("#", 1)[0] for _, block in _blocks("bash") for ln in block.splitlines()]
    lines += [c for text in PAGES.values() for c in re.findall(r"`(k1207 [^`]+)`", text)]
    return [ln.strip() for ln in lines if ln.strip().startswith("k1207 ")]


def _subparsers() -> dict:
    parser = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return action.choices


COMMANDS = _commands()


def test_the_readme_shows_commands():
    assert len(COMMANDS) >= 15
    assert {c.split()[1] for c in COMMANDS} >= {"fk", "ik", "self-motion", "view", "screenshot", "validate", "urdf"}


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_and_option_in_the_readme_exists(command):
    subparsers = _subparsers()
    tokens = shlex.split(command.replace("[", " ").replace("]", " ").replace("…", ""))
    sub = tokens[1]
    assert sub in subparsers, f"README shows `k1207 {sub}`, which is not a subcommand"
    known = {s for a in subparsers[sub]._actions for s in a.option_strings}
    options = [t.split("=", 1)[0] for t in tokens[2:] if t.startswith("-") and not re.match(r"-\d", t)]
    assert [o for o in options if o not in known] == [], f"`{command}`: unknown options for k1207 {sub}"


@pytest.mark.parametrize("sub", sorted({c.split()[1] for c in COMMANDS}))
def test_help_of_every_subcommand_in_the_readme(sub, capsys):
    with pytest.raises(SystemExit) as exc:
        main([sub, "--help"])
    assert exc.value.code == 0
    assert f"usage: k1207 {sub}" in capsys.readouterr().out


def test_scripts_the_readme_runs_exist_with_their_options():
    found = [
        m for text in PAGES.values() for m in re.findall(r"python ((?:benchmarks|tests|viz)/\w+\.py)([^`\n]*)", text)
    ]
    for script, options in found:
        path = REPO / script
        assert path.is_file(), f"README runs {script}, which does not exist"
        text = path.read_text(encoding="utf-8")
        for option in re.findall(r"--[a-z][a-z-]*", options.split("#", 1)[0]):
            assert f'"{option}"' in text, f"README passes {option} to {script}, which does not take it"


def test_the_layout_table_lists_every_module_and_only_existing_ones():
    layout = README[README.index("## Layout") :]
    listed = set(re.findall(r"`(\w+(?:\.py|/))`", layout.split("\n\n`tests/`", 1)[0]))
    modules = {p.name for p in (REPO / "src" / "k1207").glob("*.py")} - {"__init__.py"}
    packages = {p.parent.name for p in (REPO / "src" / "k1207").glob("*/__init__.py")}
    # a package may be listed as `name/` or, like the module it replaced, as `name.py`
    listed = {n[:-3] + "/" if n[:-3] in packages else n for n in listed}
    assert listed - {name + "/" for name in packages} == modules


def test_the_readme_is_short_and_links_every_docs_page():
    assert len(README.splitlines()) <= 250
    linked = {page for page in PAGES if f"]({page})" in README}
    for page in PAGES:
        if page.startswith("docs/"):
            # linked from the README, or from a docs page the README links (one step away)
            via = [p for p in linked if p.startswith("docs/") and f"]({page[len('docs/') :]})" in PAGES[p]]
            assert page in linked or via, f"the README does not link {page}"


def test_no_page_tells_the_package_s_history():
    history = re.compile(r"\b(before/now|previously|the issue|this branch|final code|used to be)\b", re.I)
    for page, text in PAGES.items():
        assert not history.search(text), f"{page}: {history.search(text).group(0)!r}"
