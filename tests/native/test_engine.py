"""The native engine through the pipeline: what it refuses, the collision scene's metrics, and the
cross-check of the binary collision against a real LIGGGHTS run."""

from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest

from orchestrator.engines import get_engine
from orchestrator.errors import InputError
from orchestrator.execute import execute
from orchestrator.paths import PROJECT_ROOT, SCENES
from orchestrator.scene import Scene, scene_from_dict
from orchestrator.scene.loading import read_toml

from .conftest import requires_liggghts, scene

#: The metric keys both DEM engines give a collision scene.
COLLISION_KEYS = {"restitution_requested", "restitution_measured", "contact_time_requested",
                  "contact_time_measured", "restitution_relative_error", "contact_time_relative_error"}


def test_registry_builds_the_native_engine():
    assert get_engine("native").name == "native"


def _raw(name: str) -> dict:
    raw = read_toml(SCENES / f"{name}.toml")
    raw["engine"] = "native"
    return raw


def _hertz(target: str, youngs_modulus: float, engine: str = "native", **material) -> Scene:
    raw = _raw("collision_native")
    del raw["material"]["contact_time"]
    raw["material"].update(contact_model="hertz", youngs_modulus=youngs_modulus, **material)
    raw["engine"] = engine
    raw["geometry"]["target"] = target
    return scene_from_dict(raw)


@pytest.mark.parametrize("target", ["grain", "wall"])
def test_elastic_hertz_impact_lasts_the_hertz_contact_time(tmp_path, target):
    """e_n = 1 (β = 0): t_c = 2.868 (m_ij² / (R_ij E*² v))^(1/5) (Johnson 1985) within 2e-4 (measured
    4e-5 and 5e-5 at t_c/100, mostly the constant's rounding) and the speed comes back to 1e-6."""
    m = execute(_hertz(target, 1e7, restitution=1.0), tmp_path).metrics
    assert abs(m["contact_time_relative_error"]) < 2e-4
    assert abs(m["restitution_relative_error"]) < 1e-6


def test_outputs_the_engine_does_not_write_are_refused():
    with pytest.raises(InputError, match="janssen_stress"):
        get_engine("native").check(scene("silo_small_native", 'outputs=["janssen_stress"]'))


def test_too_many_grains_for_the_box_are_refused():
    with pytest.raises(InputError, match="geometry.n_grains"):
        get_engine("native").check(scene("silo_small_native", "geometry.n_grains=5000"))


@pytest.mark.parametrize("target", ["grain", "wall"])
def test_collision_scene_gives_the_liggghts_metric_keys(tmp_path, target):
    """Through execute(): e_n within 0.3 % (the metric interpolates the velocity at the separation,
    an O(dt) reading: +0.23 % at t_c/100) and t_c within 0.1 %."""
    m = execute(scene("collision_native", f'geometry.target="{target}"'), tmp_path).metrics
    assert COLLISION_KEYS <= set(m)
    assert abs(m["restitution_relative_error"]) < 3e-3
    assert abs(m["contact_time_relative_error"]) < 1e-3


def test_stiffer_contacts_with_the_derived_time_step_stay_accurate(tmp_path):
    """k_n × 100 (t_c / 10, dt = t_c/100 derived from it): the same relative accuracy."""
    m = execute(scene("collision_native", "material.contact_time=1e-6"), tmp_path).metrics
    assert m["time_step"] == pytest.approx(1e-8)
    assert abs(m["restitution_relative_error"]) < 3e-3 and abs(m["contact_time_relative_error"]) < 1e-3


@requires_liggghts
@pytest.mark.parametrize("law", ["hooke", "hertz E=1e7", "hertz E=5e8"])
@pytest.mark.parametrize("target", ["grain", "wall"])
def test_binary_collision_matches_liggghts(tmp_path, target, law):
    """The same scene on both engines: the same post-collision velocities to 1e-3 relative (both
    integrate the same law with the same steps; measured agreement 3e-11 for hooke/stiffness,
    4e-10 to 2e-6 for hertz, whose force has an infinite slope at δ = 0)."""
    tables = {}
    for engine in ("liggghts", "native"):
        if law == "hooke":
            case = scene("collision_native", f'geometry.target="{target}"', f'engine="{engine}"')
        else:
            case = _hertz(target, float(law.split("=")[1]), engine)
        result = execute(case, tmp_path / engine)
        tables[engine] = pd.read_csv(result.run_dir / "tables" / "collision_trajectory.csv")
    columns = ["vz1"] if target == "wall" else ["vz1", "vz2"]
    liggghts, native = (tables[e][columns].iloc[-1].to_numpy() for e in ("liggghts", "native"))
    assert len(tables["liggghts"]) == len(tables["native"])
    assert native == pytest.approx(liggghts, rel=1e-3)


def test_a_second_process_loads_the_compiled_kernels_from_the_cache():
    """@njit(cache=True): after one process has compiled (and written the cache), another one
    finds every kernel it calls in the cache and compiles none."""
    program = ("from orchestrator.engines.native.collision import collision_system\n"
               "from orchestrator.engines.native import kernels\n"
               "from orchestrator.scene import load_scene\n"
               "from orchestrator.paths import SCENES\n"
               "system, steps = collision_system(load_scene(SCENES / 'collision_native.toml'))\n"
               "system.run(steps, trace_grains=2)\n"
               "print(sum(len(k.stats.cache_misses) for k in (kernels.advance, kernels.compute_forces)),"
               " sum(len(k.stats.cache_hits) for k in (kernels.advance, kernels.compute_forces)))\n")
    outputs = [subprocess.run([sys.executable, "-c", program], cwd=PROJECT_ROOT, capture_output=True, text=True,
                              check=True, env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}).stdout
               for _ in range(2)]
    misses, hits = (int(v) for v in outputs[1].split())
    assert misses == 0 and hits >= 2
