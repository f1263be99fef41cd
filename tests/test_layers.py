"""The layers go one way (docs/architecture.md): physics and data never import
control, analysis, presentation or the command line; control never imports
analysis, presentation or the command line; nothing but the command line
imports the command line; only the command line parses arguments or prints.
Checked from the source, so the promise is enforced."""
import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "hydrobiped"

# Layer of each package module, by its longest dotted prefix (docs/architecture.md).
LAYERS = {
    "base": {"errors", "runlog", "params", "hydraulics", "robot.model", "robot.gait",
             "robot.ik", "robot.kinematics", "robot.plancache", "robot.spline", "robot.terrain", "ident.dataset", "ident.effects", "ident.plausible",
             "ident.replay", "ident.synth"},
    "control": {"control", "joints", "robot"},
    "analysis": {"ident", "study"},
    "presentation": {"record"},
    "cli": {"cli"},
}
ORDER = ["base", "control", "analysis", "presentation", "cli"]
SUBPACKAGES = {"hydraulics", "control", "joints", "robot", "ident", "study", "record", "cli"}


def layer_of(module: str) -> str:
    """Layer of a package module: the entry of LAYERS with the longest dotted
    prefix of its name.  A module that no entry covers is an error: a new
    module must be placed in a layer when it is added."""
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        prefix = ".".join(parts[:n])
        for name, mods in LAYERS.items():
            if prefix in mods:
                return name
    raise AssertionError(f"module {module!r} is in no layer of tests/test_layers.py")


def _modules():
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(PKG).with_suffix("")
        if rel.name == "__init__" and len(rel.parts) == 1:
            continue
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        yield ".".join(parts), p


def _imports(name: str, path: Path):
    """Package modules imported by ``name`` (relative imports resolved)."""
    pkg = name.split(".")[:-1] if not path.name == "__init__.py" else name.split(".")
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = pkg[:len(pkg) - (node.level - 1)] if node.level > 1 else pkg
            mod = ".".join(base + ([node.module] if node.module else []))
            if node.module:
                yield mod
            else:                   # from . import x: a module, or a name of the package
                for a in node.names:
                    sub = PKG.joinpath(*base[0:], a.name) if base else PKG / a.name
                    is_mod = sub.with_suffix(".py").exists() or sub.is_dir()
                    # the package root (__version__) is readable from any layer
                    yield ".".join(base + [a.name]) if is_mod else ""
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("hydrobiped."):
            mod = node.module.removeprefix("hydrobiped.")
            for a in node.names:       # from hydrobiped.robot import model: the module
                sub = PKG.joinpath(*mod.split("."), a.name)
                is_mod = sub.with_suffix(".py").exists() or sub.is_dir()
                yield f"{mod}.{a.name}" if is_mod else mod


MODULES = list(_modules())


@pytest.mark.parametrize("name,path", MODULES, ids=[m for m, _ in MODULES])
def test_imports_go_one_way(name, path):
    mine = ORDER.index(layer_of(name))
    for mod in _imports(name, path):
        if not mod:
            continue
        theirs = ORDER.index(layer_of(mod))
        assert theirs <= mine, f"{name} ({ORDER[mine]}) imports {mod} ({ORDER[theirs]})"


@pytest.mark.parametrize("name,path", MODULES, ids=[m for m, _ in MODULES])
def test_only_the_command_line_parses_arguments_or_prints(name, path):
    if layer_of(name) == "cli":
        return
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
            assert "argparse" not in names, f"{name} imports argparse"
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print":
            raise AssertionError(f"{name} prints (line {node.lineno})")


def test_every_module_is_in_a_layer():
    for name, _ in MODULES:
        layer_of(name)          # raises for a module no entry covers


def test_the_package_root_holds_only_the_shared_modules():
    """New modules go into the subpackage of their layer, not the root."""
    roots = {p.stem for p in PKG.glob("*.py")} - {"__init__"}
    assert roots == {"errors", "runlog", "params"}, roots
    dirs = {p.name for p in PKG.iterdir() if (p / "__init__.py").exists()}
    assert dirs == SUBPACKAGES, dirs


@pytest.mark.parametrize("name,path", [(m, p) for m, p in MODULES if m.startswith("hydraulics")])
def test_the_plant_imports_only_the_plant(name, path):
    """The circuit, laws and linkage never see control, robot or data code."""
    for mod in _imports(name, path):
        if mod:
            assert mod.split(".")[0] in {"hydraulics", "errors", "params", "runlog"}, \
                f"{name} imports {mod}"
