"""The package layers: each package imports only packages below it, says so in package.xml, and hides
no cycle behind importlib or a function-level import.

The table is the README's "Layout" table (and DESIGN.md's): bottom up,

    hil_msgs -> hil_common -> hil_dynamics, hil_faults -> hil_sensors -> hil_adapter_bridge
             -> hil_autopilot (the device under test: it sees the platform only through hil_msgs
                and hil_common, as a real autopilot sees topics) -> hil_campaigns (everything);
    hil_drivers (PX4-style drivers over bus transactions, numpy only) sits at the bottom, beside
    hil_msgs: the bridge's MAVLink replay and the DUT's board support both run it.

The walk is over the source (ast), so an import inside a function or under ``if TYPE_CHECKING``
counts like any other.
"""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
PROJECT = ("hil_msgs", "hil_common", "hil_drivers", "hil_dynamics", "hil_faults", "hil_sensors",
           "hil_adapter_bridge", "hil_autopilot", "hil_campaigns")
# package -> the project packages it may import (besides itself)
ALLOWED: dict[str, set[str]] = {
    "hil_common": {"hil_msgs"},
    "hil_drivers": set(),  # PX4-style drivers over bus transactions: numpy only, below the bridge and the DUT
    "hil_dynamics": {"hil_msgs", "hil_common"},
    "hil_faults": {"hil_msgs", "hil_common"},
    "hil_sensors": {"hil_msgs", "hil_common", "hil_dynamics", "hil_faults"},
    "hil_adapter_bridge": {"hil_msgs", "hil_common", "hil_drivers", "hil_dynamics", "hil_faults", "hil_sensors"},
    "hil_autopilot": {"hil_msgs", "hil_common", "hil_drivers"},
    "hil_campaigns": {"hil_msgs", "hil_common", "hil_drivers", "hil_dynamics", "hil_faults", "hil_sensors",
                      "hil_adapter_bridge", "hil_autopilot"},
}
# where a function-level import of another project package is the design (a CLI that imports a
# sub-command only when it runs), not a hidden cycle
LAZY_OK = {"hil_campaigns"}


def _python_packages() -> list[str]:
    return sorted(p.name for p in SRC.iterdir() if (p / p.name / "__init__.py").is_file())


def _is_ros_dep(name: str) -> bool:
    return name in ("rclpy", "builtin_interfaces") or name.endswith(("_msgs", "_interfaces", "_srvs"))


class _Walk(ast.NodeVisitor):
    def __init__(self, pkg: str, file: Path) -> None:
        self.pkg, self.file = pkg, file
        self.imports: list[tuple[str, int, bool]] = []  # (top-level module, line, inside a function)
        self.dynamic: list[tuple[str, int]] = []
        self._depth = 0

    def visit_FunctionDef(self, node: ast.AST) -> None:  # noqa: N802
        self._depth += 1
        self.generic_visit(node)
        self._depth -= 1

    visit_AsyncFunctionDef = visit_FunctionDef  # noqa: N815

    def visit_Import(self, node: ast.Import) -> None:  # noqa: N802
        for a in node.names:
            self.imports.append((a.name.split(".")[0], node.lineno, self._depth > 0))

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:  # noqa: N802
        if node.level == 0 and node.module:
            self.imports.append((node.module.split(".")[0], node.lineno, self._depth > 0))

    def visit_Call(self, node: ast.Call) -> None:  # noqa: N802
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
        if name in ("import_module", "__import__", "spec_from_file_location") and node.args:
            arg = node.args[0]
            text = ""
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                text = arg.value
            elif isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant):
                text = str(arg.values[0].value)
            if text.split(".")[0] in PROJECT:
                self.dynamic.append((text, node.lineno))
        self.generic_visit(node)


def _walk(pkg: str) -> list[_Walk]:
    out = []
    for f in sorted((SRC / pkg / pkg).rglob("*.py")):
        w = _Walk(pkg, f)
        w.visit(ast.parse(f.read_text(), str(f)))
        out.append(w)
    return out


def _declared(pkg: str) -> set[str]:
    tree = ET.parse(SRC / pkg / "package.xml")
    tags = ("depend", "exec_depend", "build_depend", "build_export_depend")
    return {e.text.strip() for t in tags for e in tree.getroot().iter(t) if e.text}


def test_every_python_package_is_in_the_layer_table():
    assert set(_python_packages()) <= set(ALLOWED), "add the new package to ALLOWED (and the README table)"


@pytest.mark.parametrize("pkg", _python_packages())
def test_a_package_imports_only_packages_below_it(pkg: str):
    bad = [f"{w.file.relative_to(ROOT)}:{line} imports {mod}" for w in _walk(pkg)
           for mod, line, _ in w.imports if mod in PROJECT and mod != pkg and mod not in ALLOWED[pkg]]
    assert not bad, f"{pkg} may import only {sorted(ALLOWED[pkg])}:\n" + "\n".join(bad)


@pytest.mark.parametrize("pkg", _python_packages())
def test_no_importlib_of_project_modules_and_no_lazy_import_across_packages(pkg: str):
    walks = _walk(pkg)
    dyn = [f"{w.file.relative_to(ROOT)}:{line} importlib of {text!r}" for w in walks for text, line in w.dynamic]
    assert not dyn, "\n".join(dyn)
    if pkg not in LAZY_OK:
        lazy = [f"{w.file.relative_to(ROOT)}:{line} imports {mod} inside a function" for w in walks
                for mod, line, inner in w.imports if inner and mod in PROJECT and mod != pkg]
        assert not lazy, "a function-level import of another package hides the layer graph:\n" + "\n".join(lazy)


@pytest.mark.parametrize("pkg", _python_packages())
def test_package_xml_declares_exactly_the_project_and_ros_packages_the_code_imports(pkg: str):
    imported = {mod for w in _walk(pkg) for mod, _, _ in w.imports
                if mod != pkg and (mod in PROJECT or _is_ros_dep(mod))}
    declared = {d for d in _declared(pkg) if d in PROJECT or _is_ros_dep(d)}
    assert not imported - declared, f"{pkg}/package.xml does not declare {sorted(imported - declared)}"
    assert not declared - imported, f"{pkg}/package.xml declares {sorted(declared - imported)} it never imports"


def test_the_walk_sees_a_forbidden_import_and_an_importlib(tmp_path: Path):
    code = "import importlib\nfrom hil_campaigns.runner import x\n\ndef f():\n    importlib.import_module('hil_faults.models')\n"
    w = _Walk("hil_dynamics", tmp_path / "x.py")
    w.visit(ast.parse(code))
    assert ("hil_campaigns", 2, False) in w.imports and w.dynamic == [("hil_faults.models", 5)]
