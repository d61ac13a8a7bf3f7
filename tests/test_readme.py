"""The README's Quickstart stays true: two commands, and CI runs the test one."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def quickstart_commands() -> list[str]:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", section, flags=re.S)
    return [line for b in blocks for line in b.splitlines() if line and not line.startswith("#")]


def test_quickstart_has_exactly_two_commands() -> None:
    assert len(quickstart_commands()) == 2


def test_ci_runs_the_readme_test_command() -> None:
    test_command = quickstart_commands()[1]
    assert "pytest" in test_command
    assert test_command in (REPO / ".ci" / "run").read_text(encoding="utf-8")


def test_main_job_uses_a_config_that_exists() -> None:
    main_job = quickstart_commands()[0]
    configs = re.findall(r"configs/\S+\.yaml", main_job)
    assert configs and all((REPO / c).is_file() for c in configs)
