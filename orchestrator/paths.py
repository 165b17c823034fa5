"""Where the project's data files live (grainflow is installed in editable mode from its checkout)."""

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
TEMPLATES = PROJECT_ROOT / "templates"
WORKFLOWS = PROJECT_ROOT / "workflows"
SCENES = WORKFLOWS / "scenes"
