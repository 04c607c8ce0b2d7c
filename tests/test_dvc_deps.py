"""dvc.yaml against the code: every ``ddtp`` module a stage imports is one of its deps.

A stage runs ``python stages/<name>.py``; the modules it imports are found statically (``ast``), and
so are theirs, transitively, including imports inside functions and each package's ``__init__``.
Every such module's file must be a dep of the stage (the file, or a folder holding it), except the
plumbing below, which every stage shares and which changes no result (dvc.yaml's header says why it is
left out).  DVC resolves the stages (``foreach``, ``vars``) as ``dvc repro`` would; nothing is run.
"""

from __future__ import annotations

import ast
import re
from functools import cache
from pathlib import Path

import pytest

from conftest import ROOT

SRC = ROOT / "src"
# the CLI, the config schema and loading, MLflow logging, file I/O, errors, names, the process pool
# ddtp.bounds, ddtp.status, ddtp.lazy: the settings-field helper, the solver-status enum every solver
# imports, the packages' lazy exports
PLUMBING = (
    "ddtp.cli",
    "ddtp.config",
    "ddtp.tracking",
    "ddtp.io",
    "ddtp.errors",
    "ddtp.names",
    "ddtp.parallel",
    "ddtp.bounds",
    "ddtp.status",
    "ddtp.lazy",
)


def module_file(name: str) -> Path | None:
    p = SRC.joinpath(*name.split("."))
    for f in (p / "__init__.py", p.with_suffix(".py")):
        if f.is_file():
            return f
    return None


def _plumbing(name: str) -> bool:
    return any(name == p or name.startswith(p + ".") for p in PLUMBING)


def _runtime_nodes(tree: ast.AST):
    """The nodes of ``tree`` that run: ``if TYPE_CHECKING:`` blocks are for the type checker only."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))


@cache
def lazy_exports(package: str) -> dict[str, str]:
    """name -> submodule of a package whose ``__init__`` exports lazily (``ddtp.lazy.exports``)."""
    f = module_file(package)
    if f is None or f.name != "__init__.py":
        return {}
    for node in ast.parse(f.read_text()).body:
        if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == ["_EXPORTS"]:
            return {name: module for module, names in ast.literal_eval(node.value).items() for name in names}
    return {}


@cache
def direct_imports(name: str) -> frozenset[str]:
    """The ``ddtp`` modules that module ``name`` imports at run time, each with the packages above it
    (whose ``__init__`` runs first); a name a package exports lazily counts as its submodule."""
    f = module_file(name)
    package = name if f.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in _runtime_nodes(ast.parse(f.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)  # `from pkg import submodule`
            lazy = lazy_exports(base)
            found.update(f"{base}.{lazy[a.name]}" for a in node.names if a.name in lazy)
    out = set()
    for m in found:
        parts = m.split(".")
        if parts[0] != "ddtp":
            continue
        out.update(".".join(parts[:i]) for i in range(1, len(parts) + 1) if module_file(".".join(parts[:i])))
    return frozenset(out)


def imported_modules(script: Path) -> set[str]:
    """Every non-plumbing ``ddtp`` module the script imports, transitively."""
    seen: set[str] = set()
    todo = [m for m in _script_imports(script)]
    while todo:
        m = todo.pop()
        if m in seen or _plumbing(m):
            continue
        seen.add(m)
        todo.extend(direct_imports(m))
    return {m for m in seen if not _inert(m)}


def _script_imports(script: Path) -> set[str]:
    tree = ast.parse(script.read_text())
    names = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    names |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    return {m for m in names if m.split(".")[0] == "ddtp" and module_file(m)}


def _inert(name: str) -> bool:
    """A package ``__init__`` that is only a docstring (and ``__version__``) cannot change a result."""
    f = module_file(name)
    if f.name != "__init__.py":
        return False
    if lazy_exports(name):  # it only maps names to submodules, which count where they are imported
        return True
    body = ast.parse(f.read_text()).body
    return all(
        isinstance(s, ast.Expr)
        and isinstance(s.value, ast.Constant)
        or isinstance(s, ast.Assign)
        and [t.id for t in s.targets if isinstance(t, ast.Name)] == ["__version__"]
        for s in body
    )


_RENDER = re.compile(r"""\brender\(\s*["']([^"']+)["']""")


def rendered_templates(modules: set[str]) -> set[str]:
    """The report templates (``ddtp.reports.render("<name>", ...)``) that ``modules`` fill."""
    names = {n for m in modules for n in _RENDER.findall(module_file(m).read_text())}
    return {(SRC / "ddtp" / "templates" / n).relative_to(ROOT).as_posix() for n in names}


def missing_deps(cmd: str, deps: list[str]) -> list[str]:
    """The module files the stage's script imports, and the report templates they fill, that none of
    ``deps`` (files or folders) covers."""
    script = re.search(r"\bpython (stages/\w+\.py)", cmd)
    assert script, cmd
    assert script.group(1) in deps, f"{script.group(1)} is not a dep of its own stage"
    modules = imported_modules(ROOT / script.group(1))
    files = [module_file(m).relative_to(ROOT).as_posix() for m in modules] + sorted(rendered_templates(modules))
    return sorted(f for f in files if not any(f == d or f.startswith(d.rstrip("/") + "/") for d in deps))


@pytest.fixture(scope="module")
def stages():
    from dvc.repo import Repo

    with Repo(str(ROOT)) as repo:
        return {s.addressing: (s.cmd, [Path(d.def_path).as_posix() for d in s.deps]) for s in repo.index.stages}


def test_every_imported_module_is_a_dep(stages):
    assert len(stages) > 20
    missing = {name: m for name, (cmd, deps) in stages.items() if (m := missing_deps(cmd, deps))}
    assert missing == {}


def test_a_removed_dep_is_found(stages):
    """The check itself: drop one library folder from a stage and it names the files behind it."""
    cmd, deps = stages["geometry"]
    assert "src/ddtp/geometry" in deps and missing_deps(cmd, deps) == []
    found = missing_deps(cmd, [d for d in deps if d != "src/ddtp/geometry"])
    assert "src/ddtp/geometry/contour.py" in found and "src/ddtp/geometry/__init__.py" in found
    # a module imported only inside a function counts too (the benchmarks' fusion timing)
    cmd, deps = stages["benchmarks"]
    assert "src/ddtp/drone/fusion.py" in missing_deps(cmd, [d for d in deps if d != "src/ddtp/drone"])
    # and so does a report template the stage fills (ddtp.reports.render("volume.md.j2", ...))
    cmd, deps = stages["drone_report"]
    template = "src/ddtp/templates/volume.md.j2"
    assert template in deps and missing_deps(cmd, [d for d in deps if d != template]) == [template]


def test_every_stage_is_given_the_profile(stages):
    """The profile on each command line: a profile change is a changed command, so every stage reruns."""
    import yaml

    profile = yaml.safe_load((ROOT / "params.yaml").read_text())["profile"]
    assert {name for name, (cmd, _) in stages.items() if f" profile={profile}" not in cmd} == set()
