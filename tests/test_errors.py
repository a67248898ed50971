"""taichi_sph.errors: every exception class of the package in one module, reachable under
its old import paths too; and no import cycle inside the package. No Taichi."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from taichi_sph import errors

PKG = Path(__file__).resolve().parents[1] / "taichi_sph"

# modules that still define their exception class themselves; each becomes
# `from .errors import ...` when that module is next edited, and leaves this set then
PENDING = {"simulation.py": "SimulationError", "render.py": "RenderError RenderWarning",
           "viewer.py": "ViewerUnavailable"}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _exception_classes(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ClassDef):
            for b in node.bases:
                name = b.id if isinstance(b, ast.Name) else b.attr if isinstance(b, ast.Attribute) else ""
                if name.endswith(("Error", "Warning", "Exception")) or hasattr(errors, name):
                    yield node.name
                    break


def test_every_exception_class_is_defined_in_errors():
    outside = {p.relative_to(PKG).as_posix(): sorted(_exception_classes(p)) for p in PKG.rglob("*.py")
               if p.name != "errors.py"}
    outside = {k: v for k, v in outside.items() if v}
    assert {k: v for k, v in outside.items() if k not in PENDING} == {}
    for path, names in outside.items():  # the pending ones: errors.py already has an identical class
        assert names == PENDING[path].split(), path
        for name in names:
            assert hasattr(errors, name), name
    for name in ("CaseError", "BackendUnavailable", "WallInputError", "MeshError", "SimulationError",
                 "RenderError", "RenderWarning", "ViewerUnavailable"):
        cls = getattr(errors, name)
        assert cls.__module__ == "taichi_sph.errors" and cls.__doc__, name


@pytest.mark.parametrize("module, names", [
    ("taichi_sph", ("CaseError",)),
    ("taichi_sph.config", ("CaseError", "BackendUnavailable")),
    ("taichi_sph.walls.build", ("WallInputError",)),
    ("taichi_sph.walls.mesh", ("MeshError",)),
])
def test_old_import_paths_name_the_same_classes(module, names):
    mod = __import__(module, fromlist=["_"])
    for name in names:
        assert getattr(mod, name) is getattr(errors, name), (module, name)


def test_input_errors_are_value_errors():
    for cls in (errors.CaseError, errors.BackendUnavailable, errors.WallInputError, errors.MeshError,
                errors.RenderError):
        assert issubclass(cls, ValueError), cls
    assert issubclass(errors.SimulationError, RuntimeError)
    assert issubclass(errors.ViewerUnavailable, RuntimeError)
    assert issubclass(errors.RenderWarning, UserWarning)


def test_errors_imports_neither_taichi_nor_numpy():
    code = "import sys, taichi_sph.errors; print('taichi' in sys.modules, 'numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.split() == ["False", "False"], out.stderr


def _imports(name: str, path: Path) -> set:
    """The package modules `name` imports anywhere in its file (module level or inside functions)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.add(sub if sub in MODULES else target)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m in MODULES and m != name}


def test_no_import_cycle_in_the_package():
    """Lazy imports count too: a cycle through a function-level import is still a cycle."""
    graph = {name: _imports(name, path) for name, path in MODULES.items()}
    state = {}

    def visit(m, stack):
        state[m] = "open"
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                raise AssertionError(" -> ".join(stack[stack.index(d):] + [d]))
            if d not in state:
                visit(d, stack + [d])
        state[m] = "done"

    for m in MODULES:
        if m not in state:
            visit(m, [m])
    assert "taichi_sph.config" not in graph["taichi_sph.walls.motion"]
