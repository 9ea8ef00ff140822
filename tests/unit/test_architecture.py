"""The package's architecture holds (README "Layout"): layers that import only downwards (import-linter's
contracts in pyproject.toml), no import cycle, no private name imported across modules, no module-level
state that changes at run time; and the public API of the README works."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO

PACKAGE = REPO / "hdopt"
MUTATORS = {"append", "extend", "insert", "remove", "pop", "popitem", "clear", "update", "setdefault", "add",
            "discard", "move_to_end"}


def modules() -> dict[str, ast.Module]:
    """{dotted name: its syntax tree} of every module of the package."""
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = p.relative_to(REPO).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = ast.parse(p.read_text(encoding="utf-8"), filename=str(p))
    return out


def imports(name: str, tree: ast.Module):
    """(module imported, names taken from it, line) of every `from ... import` of an hdopt module in tree,
    at any depth (a function's lazy import counts)."""
    pkg = name.split(".") if tree_is_package(name) else name.split(".")[:-1]
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = pkg[: len(pkg) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        if target == "hdopt" or target.startswith("hdopt."):
            yield target, [a.name for a in node.names], node.lineno


def tree_is_package(name: str) -> bool:
    return (REPO / Path(*name.split(".")) / "__init__.py").exists()


def test_the_layers_contracts_hold():
    """import-linter: each layer imports only the layers below it, and the meshing core none of the edge
    (pandas, matplotlib, pydantic, pymoo, typer, rich, yaml, casadi, dask)."""
    r = subprocess.run([str(Path(sys.executable).with_name("lint-imports")), "--no-cache"], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2 kept, 0 broken" in r.stdout


def test_no_import_cycle_between_modules():
    mods = modules()
    graph = {m: set() for m in mods}
    for m, tree in mods.items():
        for target, names, _ in imports(m, tree):
            for n in names:                      # `from . import x` imports the module x
                sub = f"{target}.{n}"
                graph[m].add(sub if sub in mods else target)
    for m in graph:
        graph[m] = {t for t in graph[m] if t in mods and t != m and not m.startswith(t + ".")}
    state, cycles = {}, []

    def visit(m, path):
        state[m] = "open"
        for t in sorted(graph[m]):
            if state.get(t) == "open":
                cycles.append(path[path.index(t):] + [t])
            elif t not in state:
                visit(t, path + [t])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_no_private_name_is_imported_across_modules():
    bad = [f"{m}:{line} imports {n} from {target}" for m, tree in modules().items()
           for target, names, line in imports(m, tree) for n in names
           if n.startswith("_") and not n.startswith("__")]
    assert not bad, "\n".join(bad)


def test_no_module_level_state_changes_at_run_time():
    """No `global` statement, and no module-level list, dict or set that a function mutates (a memo of a
    pure function, functools.lru_cache, is not state: the same arguments give the same value)."""
    bad = []
    for m, tree in modules().items():
        containers = set()
        for node in tree.body:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(
                node, ast.AnnAssign) and node.value is not None else []
            value = getattr(node, "value", None)
            mutable = isinstance(value, (ast.List, ast.Dict, ast.Set, ast.ListComp, ast.DictComp, ast.SetComp)) or (
                isinstance(value, ast.Call) and isinstance(value.func, ast.Name)
                and value.func.id in {"list", "dict", "set", "OrderedDict", "defaultdict"})
            if mutable:
                containers |= {t.id for t in targets if isinstance(t, ast.Name)}
        for fn in (n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))):
            for node in ast.walk(fn):
                if isinstance(node, ast.Global):
                    bad.append(f"{m}:{node.lineno} global {', '.join(node.names)}")
                elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                      and isinstance(node.func.value, ast.Name) and node.func.value.id in containers
                      and node.func.attr in MUTATORS):
                    bad.append(f"{m}:{node.lineno} {node.func.value.id}.{node.func.attr}()")
                elif isinstance(node, (ast.Assign, ast.AugAssign, ast.Delete)):
                    for t in (node.targets if isinstance(node, (ast.Assign, ast.Delete)) else [node.target]):
                        if isinstance(t, ast.Subscript) and isinstance(t.value, ast.Name) and t.value.id in containers:
                            bad.append(f"{m}:{node.lineno} {t.value.id}[...] changed")
    assert not bad, "\n".join(bad)


def test_the_checks_catch_what_they_look_for(tmp_path, monkeypatch):
    """The AST checks above on a small package of their own that breaks each rule once."""
    pkg = tmp_path / "hdopt"
    (pkg / "a").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a" / "__init__.py").write_text("")
    (pkg / "a" / "x.py").write_text("from .y import _hidden\nSEEN = {}\n\ndef f():\n    SEEN['k'] = 1\n")
    (pkg / "a" / "y.py").write_text("def _hidden():\n    from . import x\n    global Z\n")
    monkeypatch.setattr(sys.modules[__name__], "REPO", tmp_path)
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    for check, words in ((test_no_import_cycle_between_modules, "hdopt.a.x -> hdopt.a.y -> hdopt.a.x"),
                         (test_no_private_name_is_imported_across_modules, "imports _hidden"),
                         (test_no_module_level_state_changes_at_run_time, "SEEN[...] changed")):
        with pytest.raises(AssertionError, match=words.replace(".", r"\.").replace("[", r"\[")):
            check()


def test_the_public_api_of_the_readme_works():
    """hdopt's top-level names (loaded lazily, so a bad config fails before the core loads) all resolve."""
    import hdopt

    a = hdopt.analyse_config(REPO / "configs" / "seed_base.yaml")
    assert a.zones.conjugate_length == pytest.approx(0.404599, abs=1e-6)
    assert isinstance(a, hdopt.Analysis) and isinstance(a.design, hdopt.Design)
    assert hdopt.analyse(a.design, hdopt.Numerics()).zones.conjugate_length == a.zones.conjugate_length
    assert hdopt.Objectives(hdopt.load_config({})).names[0] == "backlash_working_mean_um"
    with pytest.raises(AttributeError):
        hdopt.no_such_name  # noqa: B018


def test_no_undefined_names_unused_imports_or_dead_locals():
    """pyflakes' rules (ruff F) over the package, tests, benchmarks and notebooks: an undefined name in a
    notebook's dead branch or a leftover import is found here, not by a user."""
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--select", "F,E9", "--output-format", "concise",
                        "hdopt", "tests", "benchmarks", "studies"], cwd=REPO, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
