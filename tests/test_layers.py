"""The layers run one way: every import of every module, lazy ones included, read with ast.

app/kinematics (pure numpy) is the bottom; app/forces, app/meshes/, app/export/
and app/rooms/ sit above it; the two faces, app/viewer and app/web, sit side by side on top and
never import each other. Only the modules in `MOUNTS` (the server that starts the viewer and
puts the web service in front of it) may import both faces. Below the faces nothing imports
the faces' libraries (viser, FastAPI, uvicorn, websockets) or the modules that wrap them.

Inside a package the modules import each other without a cycle: not at module level, and not
through an import moved into a function to dodge one (a lazy import is still an edge; only
`if TYPE_CHECKING:` imports, which never run, are left out).
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
APP = ROOT / "app"
FACES = ("app.viewer", "app.web")
MOUNTS = {"app.server", "app.workers"}   # app.workers: the --workers launcher
#: What the kinematics core may never use: the faces' libraries and meshes.
NOT_IN_KINEMATICS = ("viser", "fastapi", "starlette", "uvicorn", "websockets", "trimesh")
#: The packages below the faces, and what none of them may import: the faces' libraries and
#: FlapLab's modules that hold or wrap them.
BELOW_FACES = ("app.kinematics", "app.forces", "app.meshes", "app.export", "app.rooms")
FACE_LIBRARIES = ("viser", "fastapi", "starlette", "uvicorn", "websockets", "app.compat",
                  "app.guarded_viser", "app.turn_recorder")


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(source: str, module: str, is_package: bool) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in `source`, wherever it stands: at the
    top, inside a function, under `if TYPE_CHECKING`, or as `importlib.import_module("...")`.
    `from a import b` counts as importing both `a` and `a.b` (b may be a submodule)."""
    package = module if is_package else module.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            base = base[:len(base) - node.level + 1] if node.level else []
            name = ".".join([*base, *([node.module] if node.module else [])])
            found.append((node.lineno, name))
            found += [(node.lineno, f"{name}.{alias.name}") for alias in node.names]
        elif (isinstance(node, ast.Call) and _is_import_module(node.func) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            found.append((node.lineno, node.args[0].value))
    return found


def _is_import_module(func: ast.expr) -> bool:
    return (isinstance(func, ast.Attribute) and func.attr == "import_module") or \
        (isinstance(func, ast.Name) and func.id == "import_module")


def within(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def imports_of(path: Path) -> list[tuple[int, str]]:
    return imports(path.read_text(), module_name(path), path.name == "__init__.py")


def violations(module: str, found: list[tuple[int, str]]) -> list[str]:
    """The imports of `module` that break a layer rule, as "line: name (rule)"."""
    if module in MOUNTS or module == "app.cli":   # the entry points sit above everything
        return []
    face = next((f for f in FACES if within(module, f)), None)
    if face is not None:
        forbidden, rule = [f for f in FACES if f != face] + sorted(MOUNTS), "the other face"
    else:
        forbidden, rule = [*FACES, *MOUNTS], "a face from below"
    bad = [f"{line}: {name} ({rule})" for line, name in found
           if any(within(name, f) for f in forbidden)]
    if within(module, "app.kinematics"):
        bad += [f"{line}: {name} (the core is pure numpy)" for line, name in found
                if any(within(name, f) for f in NOT_IN_KINEMATICS)
                or (within(name, "app") and not within(name, "app.kinematics"))]
    if any(within(module, p) for p in BELOW_FACES):
        bad += [f"{line}: {name} (a face's library from below)" for line, name in found
                if any(within(name, f) for f in FACE_LIBRARIES)]
    return bad


MODULES = sorted(APP.rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_module_imports_only_what_its_layer_may(path):
    assert not violations(module_name(path), imports_of(path))


def test_every_face_and_the_core_exist():
    """The rules are about real packages (a renamed face would pass them vacuously)."""
    names = {module_name(p) for p in MODULES}
    assert {"app.viewer", "app.web", "app.kinematics", *MOUNTS} <= names


@pytest.mark.parametrize("module, name, rule", [
    ("app.viewer.downloads", "app.web.share", "the other face"),
    ("app.web.api.export", "app.viewer", "the other face"),
    ("app.web.pages", "app.server", "the other face"),
    ("app.export.files", "app.viewer.scene", "a face from below"),
    ("app.rooms.room", "app.web", "a face from below"),
    ("app.kinematics.solver", "trimesh", "the core is pure numpy"),
    ("app.kinematics.design", "app.meshes", "the core is pure numpy"),
    ("app.export.files", "viser", "a face's library from below"),
    ("app.rooms.room", "fastapi", "a face's library from below"),
    ("app.forces.aero", "uvicorn", "a face's library from below"),
    ("app.meshes.scene", "app.compat", "a face's library from below"),
    ("app.rooms.registry", "websockets.asyncio", "a face's library from below"),
])
def test_each_rule_catches_its_breach(module, name, rule):
    assert violations(module, [(7, name)]) == [f"7: {name} ({rule})"]


def test_allowed_imports_pass():
    assert violations("app.server", [(1, "app.viewer"), (2, "app.web")]) == []
    assert violations("app.viewer.scene", [(1, "app.meshes"), (2, "app.export.files"),
                                           (3, "viser")]) == []
    assert violations("app.kinematics.solver", [(1, "numpy"), (2, "app.kinematics.se3")]) == []


def test_lazy_relative_and_dynamic_imports_are_seen():
    source = (
        "import numpy\n"
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n"
        "    from ..web.share import share_path\n"
        "def later():\n"
        "    from .. import web\n"
        "    from . import scene\n"
        "    import importlib\n"
        "    return importlib.import_module('app.server')\n")
    found = {name for _, name in imports(source, "app.viewer.downloads", is_package=False)}
    assert {"numpy", "app.web.share", "app.web", "app.viewer.scene", "app.server"} <= found
    assert {name for _, name in imports("from .geometry import EZ\n", "app.kinematics",
                                        is_package=True)} >= {"app.kinematics.geometry"}


# --- no cycle inside a package -------------------------------------------------------------

def runtime_edges(source: str, module: str, is_package: bool, known: set[str]) -> set[str]:
    """The modules of `known` that `module` imports when it runs: at module level or inside a
    function, but not under `if TYPE_CHECKING:`. `from . import x` is an edge to the
    submodule x only (the package is already being imported); `from .m import name` to m."""
    package = module if is_package else module.rpartition(".")[0]
    edges: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            edges.update(a.name for a in node.names if a.name in known)
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            base = base[:len(base) - node.level + 1] if node.level else []
            name = ".".join([*base, *([node.module] if node.module else [])])
            subs = {f"{name}.{a.name}" for a in node.names} & known
            edges.update(subs)
            if len(subs) < len(node.names) and name in known:
                edges.add(name)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(source))
    return edges - {module}


def package_of(module: str, packages: set[str]) -> str:
    return module if module in packages else module.rpartition(".")[0]


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return found


def package_graph(paths: list[Path]) -> dict[str, set[str]]:
    """Each module's runtime imports of modules in its own package (or of the package)."""
    known = {module_name(p) for p in paths}
    packages = {module_name(p) for p in paths if p.name == "__init__.py"}
    graph = {}
    for p in paths:
        module = module_name(p)
        home = package_of(module, packages)
        graph[module] = {w for w in runtime_edges(p.read_text(), module, p.name == "__init__.py",
                                                   known)
                         if package_of(w, packages) == home or w == home}
    return graph


PACKAGES = sorted({module_name(p) for p in MODULES if p.name == "__init__.py"})


@functools.cache
def app_cycles() -> list[list[str]]:
    return cycles(package_graph(MODULES))


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_cycle_inside_a_package(package):
    inside = [c for c in app_cycles() if all(within(m, package) for m in c)
              and any(package_of(m, set(PACKAGES)) == package for m in c)]
    assert inside == [], f"import cycles in {package}: {inside}"


def test_the_cycle_check_sees_lazy_cycles_and_skips_type_checking_ones():
    known = {"p", "p.a", "p.b", "p.c"}
    a = "from . import b\n"
    b = "def later():\n    from .a import x\n"
    c = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import x\n"
    graph = {"p.a": runtime_edges(a, "p.a", False, known),
             "p.b": runtime_edges(b, "p.b", False, known),
             "p.c": runtime_edges(c, "p.c", False, known)}
    assert graph == {"p.a": {"p.b"}, "p.b": {"p.a"}, "p.c": set()}
    assert cycles(graph) == [["p.a", "p.b"]]
    assert cycles({"p.a": {"p.b"}, "p.b": {"p.c"}, "p.c": set()}) == []
