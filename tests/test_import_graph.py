"""The import graph of the installed package (issue #32 item 2): no import circles, no upward import between
layers, and no function-level import but the listed lazy ones, each with its reason.

The walk reads the source of every module of the installed ``sb3_span`` (found with importlib and pkgutil, the
way setup.cfg's package_dir installs ``envs/`` and ``zoo/``) with :mod:`ast`; it imports nothing but the
``sb3_span`` package itself. The tests at the end plant a circle, an upward import and a function-level import
in a small fake package, so a walker that sees nothing cannot pass.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import pkgutil
import uuid
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from sb3_span.algorithms import ALGORITHMS

ROOT = "sb3_span"
#: Layers, lowest first: a module may import modules of its own layer and of those below, never above. A
#: module's layer is its longest listed package; the package face ``sb3_span`` (which exports the
#: algorithms lazily) sits with the algorithms. Every subpackage of ``sb3_span`` must be listed. The
#: algorithms' packages are read from the one table (a new algorithm of this package is one row there).
LAYERS = {
    "sb3_span.envs": 0,  # the simulator: numpy, scipy, HiGHS; no learning code
    "sb3_span.common": 1,  # learning code every algorithm shares
    **{module: 2 for module, _ in ALGORITHMS.values() if module.startswith(f"{ROOT}.")},  # the algorithms
    "sb3_span": 2,
    "sb3_span.marl": 3,  # decentralised training over the algorithms
    "sb3_span.zoo": 4,  # the rl-zoo plugin and the experiment harness
}
#: The function-level imports the library may hold: (importing module, top-level package imported) -> why
#: that import stays lazy. Anything else belongs at module level, so a new function-level import fails
#: :func:`test_function_level_imports_are_the_listed_lazy_ones` until it is moved up or listed here.
LAZY_IMPORTS = {
    ("sb3_span.envs.render", "matplotlib"): "drawing only: matplotlib would add ~0.2 s to every import of the simulator",
    ("sb3_span.envs.span_env", "matplotlib"): "render_mode='human' only: pyplot (~0.6 s) stays out of the simulator",
    (
        "sb3_span.envs.stability_reference",
        "scipy",
    ): "the linprog cross-check only: scipy.optimize would add ~0.4 s to the simulator",
    ("sb3_span.envs.plan_dataset", "minari"): "Minari is the optional 'data' extra",
    ("sb3_span.envs.planner_cli", "minari"): "Minari is the optional 'data' extra (checked only with --minari)",
    ("sb3_span.envs.fabrication.cell", "pybullet"): "pybullet is the optional 'fabrication' extra",
    ("sb3_span.envs.fabrication.cell", "pybullet_utils"): "part of pybullet, the optional 'fabrication' extra",
    ("sb3_span.envs.fabrication.path_planner", "ompl"): "ompl is optional within the 'fabrication' extra",
    ("sb3_span.zoo.experiments.cluster", "ray"): "Ray is the optional 'distributed' extra",
}


@dataclass(frozen=True)
class Import:
    importer: str  # module name
    target: str  # the imported module: a module of the walked package, else the dotted name as written
    lineno: int
    where: str  # "module" (runs on import), "function", "type_checking" or "main" (an ``if __name__`` block)


def package_modules(root: str, packages: Iterable[str] = ()) -> dict[str, Path]:
    """Every module of the installed package ``root`` -> its source file, found through importlib's specs
    (``packages``: subpackages that live elsewhere, as package_dir maps them, found the same way)."""
    modules: dict[str, Path] = {}

    def walk(name: str, locations: Iterable[str]) -> None:
        for info in pkgutil.iter_modules(list(locations)):
            full = f"{name}.{info.name}"
            folder = Path(info.module_finder.path)  # type: ignore[union-attr]
            if info.ispkg:
                modules[full] = folder / info.name / "__init__.py"
                walk(full, [str(folder / info.name)])
            else:
                modules[full] = folder / f"{info.name}.py"

    for name in dict.fromkeys([root, *packages]):
        if name in modules and name != root:
            continue  # found under its parent's folder already (an installed wheel)
        spec = importlib.util.find_spec(name)
        assert spec is not None and spec.origin and spec.submodule_search_locations is not None, name
        modules[name] = Path(spec.origin)
        walk(name, spec.submodule_search_locations)
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _is_main(test: ast.expr) -> bool:
    return ast.unparse(test) in ("__name__ == '__main__'", "'__main__' == __name__")


def imports_of(name: str, path: Path, modules: dict[str, Path]) -> Iterator[Import]:
    """The import statements of one module, each resolved to the module it loads."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]

    def resolve(node: ast.Import | ast.ImportFrom) -> Iterator[str]:
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                known = [".".join(parts[:i]) for i in range(len(parts), 0, -1) if ".".join(parts[:i]) in modules]
                yield known[0] if known else alias.name
            return
        if node.level:
            base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
            source = ".".join(base + ([node.module] if node.module else []))
        else:
            source = node.module or ""
        for alias in node.names:
            yield f"{source}.{alias.name}" if f"{source}.{alias.name}" in modules else source

    def visit(node: ast.AST, where: str) -> Iterator[Import]:
        for child in ast.iter_child_nodes(node):
            here = where
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                here = "function"
            elif isinstance(child, ast.If) and where == "module" and _is_type_checking(child.test):
                yield from (i for s in child.body for i in visit(ast.Module(body=[s], type_ignores=[]), "type_checking"))
                yield from (i for s in child.orelse for i in visit(ast.Module(body=[s], type_ignores=[]), where))
                continue
            elif isinstance(child, ast.If) and where == "module" and _is_main(child.test):
                here = "main"
            if isinstance(child, ast.Import | ast.ImportFrom):
                for target in resolve(child):
                    yield Import(name, target, child.lineno, here)
            else:
                yield from visit(child, here)

    yield from visit(ast.parse(path.read_text(encoding="utf-8"), str(path)), "module")


def import_graph(modules: dict[str, Path]) -> list[Import]:
    return [imp for name, path in sorted(modules.items()) for imp in imports_of(name, path, modules)]


def import_circles(modules: dict[str, Path], imports: list[Import]) -> list[list[str]]:
    """The import circles among the imports that run when a module is imported (neither ``TYPE_CHECKING``
    nor ``__main__`` blocks nor function bodies): each strongly connected component of two or more modules,
    or one that imports itself. Importing ``a.b.c`` runs ``a.b`` first unless the importer is inside it, so
    that edge counts too."""
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for imp in imports:
        if imp.where != "module" or imp.target not in modules:
            continue
        graph[imp.importer].add(imp.target)
        parts = imp.target.split(".")
        for i in range(1, len(parts)):
            parent = ".".join(parts[:i])
            if parent in modules and not (imp.importer == parent or imp.importer.startswith(parent + ".")):
                graph[imp.importer].add(parent)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def connect(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph[v]:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return circles


def layer_of(module: str, layers: dict[str, int]) -> int | None:
    owners = [p for p in layers if module == p or module.startswith(p + ".")]
    return layers[max(owners, key=len)] if owners else None


def upward_imports(imports: list[Import], layers: dict[str, int]) -> list[str]:
    """Imports of a module of a higher layer than the importer's, wherever the import sits (a function-level
    or ``TYPE_CHECKING`` import still ties the layer to the one above)."""
    out = []
    for imp in imports:
        mine, theirs = layer_of(imp.importer, layers), layer_of(imp.target, layers)
        if mine is not None and theirs is not None and theirs > mine:
            out.append(f"{imp.importer} (layer {mine}) line {imp.lineno} imports {imp.target} (layer {theirs})")
    return out


def function_level_imports(imports: list[Import]) -> dict[tuple[str, str], list[int]]:
    """(module, imported top-level package) -> the lines of its function-level imports of that package."""
    out: dict[tuple[str, str], list[int]] = {}
    for imp in imports:
        if imp.where == "function":
            out.setdefault((imp.importer, imp.target.split(".")[0]), []).append(imp.lineno)
    return out


# -- the installed package ---------------------------------------------------------------------------------
def _installed() -> tuple[dict[str, Path], list[Import]]:
    modules = package_modules(ROOT, [p for p in LAYERS if p != ROOT])
    return modules, import_graph(modules)


def test_the_walk_finds_every_layer_and_every_subpackage_has_one():
    modules, _ = _installed()
    for known in (
        "sb3_span.envs.task",
        "sb3_span.envs.fabrication.cell",
        "sb3_span.sacd.sacd",
        "sb3_span.zoo.experiments.cli",
    ):
        assert known in modules
    packages = {m for m, p in modules.items() if p.name == "__init__.py" and m.count(".") == 1}
    assert packages == set(LAYERS) - {ROOT}, "give every subpackage of sb3_span a layer in LAYERS"


def test_no_import_circles():
    modules, imports = _installed()
    circles = import_circles(modules, imports)
    assert not circles, "import circles (each a set of modules that import one another):\n" + "\n".join(
        " <-> ".join(c) for c in circles
    )


def test_no_upward_imports_between_layers():
    _, imports = _installed()
    up = upward_imports(imports, LAYERS)
    assert not up, "imports of a higher layer (envs < common < sacd, a2c_mask < marl < zoo):\n" + "\n".join(up)


def test_function_level_imports_are_the_listed_lazy_ones():
    _, imports = _installed()
    found = function_level_imports(imports)
    unlisted = {k: v for k, v in found.items() if k not in LAZY_IMPORTS}
    assert not unlisted, (
        "function-level imports outside LAZY_IMPORTS: move them to module level (or, for a heavy optional "
        "dependency, list them with the reason):\n"
        + "\n".join(f"{m} imports {p} at lines {v}" for (m, p), v in unlisted.items())
    )
    assert set(LAZY_IMPORTS) <= set(found), f"stale LAZY_IMPORTS entries: {sorted(set(LAZY_IMPORTS) - set(found))}"
    assert all(reason.strip() for reason in LAZY_IMPORTS.values())


# -- the walker on a planted fake package ------------------------------------------------------------------
def _fake_package(tmp_path: Path, monkeypatch, files: dict[str, str]) -> tuple[dict[str, Path], list[Import]]:
    """The modules and imports of a package ``fakepkg`` (``low`` and ``high`` subpackages) made of ``files``."""
    name = f"fakepkg_{uuid.uuid4().hex}"  # a fresh name: find_spec imports the package, and sys.modules keeps it
    for rel, text in {"__init__.py": "", "low/__init__.py": "", "high/__init__.py": "", **files}.items():
        path = tmp_path / name / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text.replace("fakepkg", name))
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    modules = package_modules(name, [f"{name}.low", f"{name}.high"])
    back = lambda s: s.replace(name, "fakepkg")  # noqa: E731
    return {back(m): p for m, p in modules.items()}, [
        Import(back(i.importer), back(i.target), i.lineno, i.where) for i in import_graph(modules)
    ]


FAKE_LAYERS = {"fakepkg.low": 0, "fakepkg": 1, "fakepkg.high": 1}


def test_the_walker_finds_a_planted_circle_and_an_upward_import(tmp_path, monkeypatch):
    modules, imports = _fake_package(
        tmp_path,
        monkeypatch,
        {
            "low/a.py": "from fakepkg.high import b\n",  # upward, and one half of a circle
            "high/b.py": "from ..low.a import x\n",  # relative: the other half
            "high/c.py": "import fakepkg.high.d\n",
            "high/d.py": "from . import c\n",
            "high/e.py": "from fakepkg.low import a\n",  # downward: fine
        },
    )
    assert {"fakepkg.low.a", "fakepkg.high.b", "fakepkg.high.c", "fakepkg.high.d", "fakepkg.high.e"} <= set(modules)
    assert import_circles(modules, imports) == [["fakepkg.high.b", "fakepkg.low.a"], ["fakepkg.high.c", "fakepkg.high.d"]]
    assert upward_imports(imports, FAKE_LAYERS) == ["fakepkg.low.a (layer 0) line 1 imports fakepkg.high.b (layer 1)"]


def test_the_walker_skips_what_does_not_run_on_import_and_finds_function_level_imports(tmp_path, monkeypatch):
    modules, imports = _fake_package(
        tmp_path,
        monkeypatch,
        {
            "high/g.py": "from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n    from fakepkg.high.h import z\n",
            "high/h.py": "import fakepkg.high.g\n\nif __name__ == '__main__':\n    import fakepkg.high.i\n",
            "high/i.py": "def f():\n    import json\n    from fakepkg.high import h\n",
        },
    )
    assert import_circles(modules, imports) == []
    assert function_level_imports(imports) == {("fakepkg.high.i", "json"): [2], ("fakepkg.high.i", "fakepkg"): [3]}
    where = {(i.importer, i.target): i.where for i in imports}
    assert where[("fakepkg.high.g", "fakepkg.high.h")] == "type_checking"
    assert where[("fakepkg.high.h", "fakepkg.high.i")] == "main"
    assert where[("fakepkg.high.h", "fakepkg.high.g")] == "module"


def test_the_walker_finds_a_circle_through_a_package_init(tmp_path, monkeypatch):
    """Importing ``low.l`` from outside ``low`` runs ``low/__init__`` first; a sibling's import does not."""
    modules, imports = _fake_package(
        tmp_path,
        monkeypatch,
        {
            "low/__init__.py": "from fakepkg.low import k\nfrom fakepkg.high.m import n\n",
            "low/k.py": "import fakepkg.low.l\n",  # inside low: no edge back to low/__init__
            "low/l.py": "q = 1\n",
            "high/m.py": "from fakepkg.low.l import q\n\nn = 1\n",
        },
    )
    assert import_circles(modules, imports) == [["fakepkg.high.m", "fakepkg.low"]]
