"""The layering rules of DESIGN.md section 2 (drawn in docs/architecture.md), checked on the source."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "perception", "motion", "drivers", "cell")
# Which of the project's packages each package may import; the leaf imports none of them.
MAY_IMPORT = {
    "core": (),
    "perception": ("core",),
    "motion": ("core",),
    "drivers": ("core", "motion"),  # robot models, kinematics and the brake's trajectory
    "cell": PACKAGES,
}
SIMULATOR = ("pybullet", "pybullet_data")


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def imported(package: str, banned: tuple[str, ...], outside: str | None = None) -> list[str]:
    """Imports of ``banned`` modules by ``package``'s files (not counting those under ``outside``)."""
    bad = []
    for path in sorted((REPO / package).rglob("*.py")):
        if outside is not None and path.is_relative_to(REPO / outside):
            continue
        bad += [
            f"{path.relative_to(REPO)} imports {name}"
            for name in imports_of(path)
            if any(name == b or name.startswith(b + ".") for b in banned)
        ]
    return bad


@pytest.mark.parametrize("package", PACKAGES)
def test_each_package_imports_only_the_layers_below_it(package: str) -> None:
    banned = tuple(p for p in PACKAGES if p != package and p not in MAY_IMPORT[package])
    assert imported(package, banned) == []


def test_only_the_sim_drivers_import_the_simulator() -> None:
    for package in PACKAGES:
        assert imported(package, SIMULATOR, outside="drivers/sim") == []


def test_only_the_lab_reaches_the_sim_drivers() -> None:
    # The controller talks to hardware through drivers.base and the registry; the scenario runner,
    # the scorer's journals and the sim experiment tools live in cell/lab/.
    assert imported("cell", ("drivers.sim",), outside="cell/lab") == []
    assert imported("drivers", ("drivers.sim",), outside="drivers/sim") == []
