"""Real runs to report on, and a real headless Chromium to look at the pages with.

The runs: a 20-run study of the semi-analytic Couette scene (plate velocity swept, seconds in
all), three DOLFINx Couette runs that differ in their mesh (an accuracy-against-cost page) and the
semi-analytic engine on the very scene of one of them (an engine comparison).

The browser is Debian's ``chromium`` driven by playwright (never a downloaded browser). Without
it the browser tests are skipped, except under CI (env ``CI`` set), where they fail: CI installs
chromium (Makefile DEBIAN_PACKAGES).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from orchestrator.paths import SCENES

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: what lets Chromium run headless as root in a container, with no network calls of its own
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
GRAINFLOW = [sys.executable, "-m", "orchestrator.cli.main"]
PLATE_VELOCITIES = [round(0.01 * (i + 1), 2) for i in range(20)]  # m/s
FEM_CELLS = (8, 16, 32)


def grainflow(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    return subprocess.run([*GRAINFLOW, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@dataclass(frozen=True)
class Results:
    root: Path
    study: Path
    fem: list[Path]
    analytic_twin: Path


@pytest.fixture(scope="session")
def results(tmp_path_factory) -> Results:
    """The study and FEM runs of the module text, in one results root."""
    from orchestrator.execute import execute
    from orchestrator.scene import load_scene
    from orchestrator.study import load_study, run_study

    root = tmp_path_factory.mktemp("results")
    definition = root / "plate_velocity_sweep.toml"
    definition.write_text(
        'name = "plate_velocity_sweep"\n'
        f'scene = "{(SCENES / "couette_analytic.toml").as_posix()}"\n'
        f'[sweep]\n"geometry.plate_velocity" = {PLATE_VELOCITIES}\n')
    study, scenes = load_study(definition)
    outcome = run_study(study, scenes, root)
    assert outcome.failed == [] and len(outcome.rows) == 20
    fem = [execute(load_scene(SCENES / "couette_fenicsx.toml", [f"numerics.cells={n}"]), root).run_dir
           for n in FEM_CELLS]
    twin = execute(load_scene(SCENES / "couette_fenicsx.toml", ["engine='analytic'", f"numerics.cells={FEM_CELLS[-1]}"]),
                   root).run_dir
    return Results(root, outcome.path, fem, twin)


@dataclass
class PageView:
    """What the browser saw of a page."""

    images: list[dict]
    console_errors: list[str]
    text: str

    @property
    def broken(self) -> list[dict]:
        return [i for i in self.images if not i["complete"] or i["naturalWidth"] == 0]


@pytest.fixture(scope="session")
def browser(tmp_path_factory):
    """A function ``view(html_file) -> PageView`` that loads a page in headless Chromium."""
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed: CI must install it (Makefile DEBIAN_PACKAGES)")
        pytest.skip("chromium not installed (apt-get install chromium)")
    if os.environ.get("CI"):
        from playwright.sync_api import sync_playwright
    else:
        sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(profile), executable_path=CHROMIUM, args=CHROMIUM_FLAGS, headless=True)

        def view(page_file: Path) -> PageView:
            page = context.new_page()
            errors: list[str] = []
            page.on("console", lambda message: errors.append(message.text) if message.type == "error" else None)
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.goto(Path(page_file).resolve().as_uri(), wait_until="load")
            images = page.evaluate(
                "Array.from(document.images).map(i => ({src: i.src.slice(0, 40), alt: i.alt,"
                " complete: i.complete, naturalWidth: i.naturalWidth}))")
            text = page.inner_text("body")
            page.close()
            return PageView(images, errors, text)

        yield view
        context.close()


@pytest.fixture(scope="session")
def silo_run(tmp_path_factory):
    """A short real LIGGGHTS discharge of silo_small with particle VTK files: (scene, RunResult)."""
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed")
    from orchestrator.execute import execute
    from orchestrator.scene import load_scene

    scene = load_scene(SCENES / "silo_small.toml", [
        "outputs=['flow_rate', 'orifice_packing', 'velocity_profiles', 'particles_vtk']",
        "numerics.duration=0.05", "numerics.output_interval=0.01"])
    return scene, execute(scene, tmp_path_factory.mktemp("silo"))


#: time steps of the LIGGGHTS collisions of :func:`collisions`, as fractions of t_c
COLLISION_STEP_FRACTIONS = (0.04, 0.02, 0.01)


@pytest.fixture(scope="session")
def collisions(tmp_path_factory) -> list[Path]:
    """The LIGGGHTS binary collision at three time steps (seconds each), a DEM accuracy page, and
    the native engine on the last one's scene."""
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed")
    from orchestrator.execute import execute
    from orchestrator.scene import load_scene

    root = tmp_path_factory.mktemp("collisions")
    runs = [execute(load_scene(SCENES / "collision_liggghts.toml", [f"numerics.time_step_fraction={f}"]), root).run_dir
            for f in COLLISION_STEP_FRACTIONS]
    # the native DEM on the finest collision's very scene: an engine comparison
    finest = [f"numerics.time_step_fraction={COLLISION_STEP_FRACTIONS[-1]}", "engine='native'"]
    return runs + [execute(load_scene(SCENES / "collision_liggghts.toml", finest), root).run_dir]
