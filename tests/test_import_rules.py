"""The layering rules of DESIGN.md section 2, checked on the source."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def modules(package: str) -> list[Path]:
    return sorted((REPO / package).rglob("*.py"))


def offending(package: str, banned: tuple[str, ...], allowed_files: tuple[str, ...] = ()) -> list[str]:
    bad = []
    for path in modules(package):
        if path.name in allowed_files:
            continue
        for name in imports_of(path):
            if any(name == b or name.startswith(b + ".") for b in banned):
                bad.append(f"{path.relative_to(REPO)} imports {name}")
    return bad


@pytest.mark.parametrize("package", ["perception", "motion"])
def test_pure_packages_do_not_import_the_simulator(package: str) -> None:
    assert offending(package, ("pybullet", "pybullet_data", "drivers.sim")) == []


def test_drivers_do_not_import_the_controller() -> None:
    assert offending("drivers", ("cell",)) == []


def test_controller_reaches_the_simulator_only_from_its_sim_tools() -> None:
    # sim_tools.py holds the sim-only commands (world show, detect, benchmarks, record, dataset);
    # the scenario runner fills scenes, journals ground truth and applies suites to sim configs
    # (scenario.py, scenario_suite.py). The controller modules go through drivers.base and the
    # registry.
    assert offending("cell", ("pybullet", "pybullet_data")) == []
    sim_side = ("sim_tools.py", "scenario.py", "scenario_suite.py")
    assert offending("cell", ("drivers.sim",), allowed_files=sim_side) == []
