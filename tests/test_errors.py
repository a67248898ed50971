"""taichi_sph.errors: every exception class of the package in one module, reachable under
its old import paths too; and no import cycle inside the package. No Taichi."""

import ast
import builtins
import copy
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import TINY_CASE
from taichi_sph import errors
from taichi_sph.config import validate

PKG = Path(__file__).resolve().parents[1] / "taichi_sph"

# modules that still define their exception class themselves; each becomes
# `from .errors import ...` when that module is next edited, and leaves this set then
PENDING = {}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _is_exception_name(name: str) -> bool:
    known = getattr(errors, name, None) or getattr(builtins, name, None)
    return name.endswith(("Error", "Warning", "Exception")) or (
        isinstance(known, type) and issubclass(known, BaseException))


def _exception_classes(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ClassDef):
            for b in node.bases:
                name = b.id if isinstance(b, ast.Name) else b.attr if isinstance(b, ast.Attribute) else ""
                if _is_exception_name(name):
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


# --------------------------------------------------------------------------- locations

@pytest.mark.parametrize("args, kw, text", [
    (("fluid",), {"key": "viscosity"}, "[fluid] viscosity"),
    (("case",), {}, "[case]"),
    (("walls", 1, "tank", "motion.type"), {"array": True}, "[[walls]] #2 ('tank') motion.type"),
    (("walls",), {"name": "tank", "key": "motion", "array": True}, "[[walls]] 'tank' motion"),
    (("walls",), {"key": "motion", "array": True}, "[[walls]] motion"),
    (("fluid_blocks", 0), {"array": True}, "[[fluid_blocks]] #1"),
    (("fluid_blocks", 2, None, "min/max"), {"array": True}, "[[fluid_blocks]] #3 min/max"),
    (("probes",), {"array": True}, "[[probes]]"),
])
def test_where_names_section_entry_and_key(args, kw, text):
    assert errors.where(*args, **kw) == text


def test_checker_message_format():
    chk = errors.Checker("case.toml")
    with pytest.raises(errors.CaseError, match=r"^case\.toml: \[fluid\] viscosity: expected a number >= 0 "
                                               r"\[Pa s\], got -1\.0$"):
        chk.fail(errors.where("fluid", key="viscosity"), "a number >= 0 [Pa s]", -1.0)
    with pytest.raises(errors.CaseError, match=r"^case\.toml: \[\[walls\]\]: expected at least one entry$"):
        chk.fail(errors.where("walls", array=True), "at least one entry", show_got=False)
    with pytest.raises(errors.CaseError, match=r"^case\.toml: \[case\]: free text$"):
        chk.error("[case]", "free text")


def test_motion_errors_of_a_case_name_the_wall_by_number_and_name():
    raw = copy.deepcopy(TINY_CASE)
    raw["walls"].append({"name": "paddle", "shape": "box", "min": [0.1, 0.1], "max": [0.2, 0.2],
                         "fluid_side": "outside", "motion": {"type": "translation"}})
    with pytest.raises(errors.CaseError) as exc:
        validate(raw, "case.toml")
    assert str(exc.value).startswith("case.toml: [[walls]] #2 ('paddle') motion.velocity: missing"), exc.value
