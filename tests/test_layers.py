"""The layers go one way (docs/architecture.md): physics and data never import
control, analysis, presentation or the command line; control never imports
analysis, presentation or the command line; nothing but the command line
imports the command line; only the command line parses arguments or prints.
Checked from the source, so the promise is enforced."""
import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "hydrobiped"

LAYERS = {
    "base": {"errors", "runlog", "params", "laws", "linkage", "circuit", "bench", "sensors",
             "poppet", "robot", "gait", "ik", "effects", "dataset", "plausible", "replay",
             "synth", "disturbance", "footsteps", "terrain", "spline", "plancache"},
    "control": {"controllers", "actuation", "hydraulic_hip", "experiments", "walk", "attach",
                "walk_balance", "walk_refs", "robot_params",
                "joint_spec", "joint_kernel", "mjcf_joints"},
    "analysis": {"diagnose", "study", "calibration", "noise_model", "diagnose_fit",
                 "diagnose_search", "diagnose_report"},
    "presentation": {"recording", "review", "plots", "live", "recording_push"},
}
ORDER = ["base", "control", "analysis", "presentation", "cli"]


def layer_of(module: str) -> str:
    """Layer of a package module (``cmd_*``, ``cli``, ``cliargs`` and anything
    not listed above are the command line)."""
    top = module.split(".")[0]
    for name, mods in LAYERS.items():
        if top in mods:
            return name
    return "cli"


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
            yield node.module.removeprefix("hydrobiped.")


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


def test_layer_table_covers_every_module():
    listed = set().union(*LAYERS.values())
    tops = {m.split(".")[0] for m, _ in MODULES}
    cli = {t for t in tops if t not in listed}
    assert all(t == "cli" or t.startswith("cmd_") or t == "cliargs" for t in cli), cli
