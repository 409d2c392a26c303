"""The layers run one way: every import of every module, lazy ones included, read with ast.

app/kinematics (pure numpy) is the bottom; app/forces, app/meshes/, app/export/
and app/rooms/ sit above it; the two faces, app/viewer and app/web, sit side by side on top and
never import each other. Only the modules in `MOUNTS` (the server that starts the viewer and
puts the web service in front of it) may import both faces.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
APP = ROOT / "app"
FACES = ("app.viewer", "app.web")
MOUNTS = {"app.server", "app.workers"}   # app.workers: the --workers launcher
#: What the kinematics core may never use: the faces' libraries and meshes.
NOT_IN_KINEMATICS = ("viser", "fastapi", "starlette", "uvicorn", "websockets", "trimesh")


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
    if within(module, "app.export"):
        bad += [f"{line}: {name} (documents do not import viser)" for line, name in found
                if within(name, "viser")]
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
    ("app.export.files", "viser", "documents do not import viser"),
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
