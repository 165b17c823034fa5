"""The binary collision scene on the native engine: the same set-up as the LIGGGHTS deck.

Two grains head-on along z (the lower one at -(R + gap/2) moving up at v/2, the upper one
mirrored) or one grain falling on the plane z = 0 from R + gap, gap = COLLISION_GAP t_c v; the
run lasts gap/v + (1 + COLLISION_TAIL) t_c, and the trajectory is recorded at every step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from orchestrator.analysis.collision import collision_metrics
from orchestrator.engines.native import kernels
from orchestrator.engines.native.system import STATUS_TEXT, DemSystem, RunReport, Wall, scene_pair_laws
from orchestrator.errors import SolverError
from orchestrator.io.atomic import atomic_write_text
from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import CollisionGeometry, Effect, Scene
from orchestrator.scene.derived import dem_contact

#: The grains start this fraction of t_c × closing speed apart, and the run lasts until this many
#: t_c after the expected end of contact (the LIGGGHTS deck's values, so both record the same span).
COLLISION_GAP = 0.25
COLLISION_TAIL = 0.5


def collision_system(scene: Scene) -> tuple[DemSystem, int]:
    """The scene's grains, walls and laws, and the number of steps to run."""
    geo = scene.geometry
    assert isinstance(geo, CollisionGeometry)
    contact = dem_contact(scene)
    mat = scene.material
    r = mat.diameter / 2
    pair = contact.grain_wall if geo.target == "wall" else contact.grain_grain
    v = geo.impact_velocity
    gap = COLLISION_GAP * pair.contact_time * v
    steps = math.ceil((gap / v + (1.0 + COLLISION_TAIL) * pair.contact_time) / contact.time_step)
    if geo.target == "wall":
        x, vel, walls = [[0, 0, r + gap]], [[0, 0, -v]], [Wall.plane(2, 0.0)]
    else:
        x, vel, walls = [[0, 0, -(r + gap / 2)], [0, 0, r + gap / 2]], [[0, 0, v / 2], [0, 0, -v / 2]], []
    # as in the deck: grain-wall friction only with the wall_friction effect (which collision
    # scenes cannot name, so a wall impact is frictionless on both engines)
    gg, gw = scene_pair_laws(scene, contact)
    system = DemSystem(
        x=np.array(x, dtype=float), v=np.array(vel, dtype=float), radius=r, mass=contact.grain_mass,
        grain_grain=gg, grain_wall=gw, dt=contact.time_step, skin=0.25 * mat.diameter, walls=walls,
        gravity=(0.0, 0.0, -scene.gravity) if scene.has(Effect.GRAVITY) else (0.0, 0.0, 0.0),
        rotation=scene.has(Effect.ROTATION),
    )
    return system, steps


def trajectory_table(report: RunReport, dt: float) -> pd.DataFrame:
    """Columns t, z1, vz1 (and z2, vz2) of the traced grains, one row per step."""
    trace = report.trace
    table = {"t": (np.arange(trace.shape[0]) + 1) * dt}
    for k in range(trace.shape[1]):
        table[f"z{k + 1}"] = trace[:, k, 2]
    for k in range(trace.shape[1]):
        table[f"vz{k + 1}"] = trace[:, k, 5]
    return pd.DataFrame(table)


def run_collision(scene: Scene, run: RunDirectory) -> dict[str, Any]:
    """Run the collision, write ``work/collision.txt`` and return the collision metrics."""
    system, steps = collision_system(scene)
    report = system.run(steps, trace_grains=system.x.shape[0])
    table = trajectory_table(report, system.dt)
    atomic_write_text(run.work / "collision.txt", table.to_csv(sep=" ", index=False, float_format="%.15g"))
    if report.status != kernels.OK:
        raise SolverError(f"native collision stopped after {report.steps} of {steps} steps: "
                          f"{STATUS_TEXT[report.status]}")
    return {"steps_planned": steps, **collision_metrics(scene, run, table)}
