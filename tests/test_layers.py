"""Who imports whom (DESIGN.md): the faces and the steps see devices only through the cell and the protocols."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src" / "mgtui"
ALLOWED = {"mgtui.devices", "mgtui.devices.protocols"}


def imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names if node.module == "mgtui.devices")
    return names


@pytest.mark.parametrize("layer", ["tui", "cli", "procedures"])
def test_faces_and_steps_import_no_device_module(layer):
    wrong = {f"{path.relative_to(SRC)}: {name}"
             for path in (SRC / layer).rglob("*.py")
             for name in imported_modules(path)
             if name.startswith("mgtui.devices") and name not in ALLOWED}
    assert not wrong, sorted(wrong)
