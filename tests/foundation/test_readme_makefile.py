"""The README's two set-up commands are the Makefile's, and CI calls the test one."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _make_targets() -> set[str]:
    text = (ROOT / "Makefile").read_text()
    return set(re.findall(r"^([a-z][\w-]*):", text, flags=re.M))


def test_readme_commands_are_makefile_targets():
    readme = (ROOT / "README.md").read_text()
    commands = re.findall(r"^make (\w+)", readme, flags=re.M)
    assert commands[:2] == ["demo", "test"]
    assert {"demo", "test"} <= _make_targets()


def test_ci_runs_the_readme_test_command():
    lines = [l for l in (ROOT / ".ci" / "run").read_text().splitlines() if l and not l.startswith("#")]
    assert "make test" in lines


def test_make_knows_both_targets_without_running_them():
    for target in ("demo", "test"):
        res = subprocess.run(["make", "-n", target], cwd=ROOT, capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
        assert "pytest" in res.stdout if target == "test" else "workflows/demo.py" in res.stdout


def test_install_is_idempotent_once_installed():
    """With the venv in place, `make install` touches nothing: no apt, no pip."""
    res = subprocess.run(["make", "-n", "install"], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0
    # -n prints the system-packages check (a read-only dpkg query) but no venv/pip step
    assert "pip install" not in res.stdout, res.stdout


def test_scene_reference_is_current():
    from orchestrator.scene.reference import scene_reference_markdown

    assert (ROOT / "docs" / "scenes.md").read_text() == scene_reference_markdown(), (
        "docs/scenes.md is stale: python -m orchestrator.scene.reference > docs/scenes.md"
    )
