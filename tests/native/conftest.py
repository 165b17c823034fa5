"""Shared pieces of the native-engine tests: a grain of the collision scene's material and small
DemSystem builders for the verification cases (every test runs the real compiled kernels)."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from orchestrator.analysis.silo import orifice_bounds
from orchestrator.analysis.silo_levels import silo_levels
from orchestrator.engines.native.silo import silo_walls
from orchestrator.engines.native.system import DemSystem, PairLaw, Wall
from orchestrator.paths import SCENES
from orchestrator.scene import Scene, load_scene
from orchestrator.theory.contact import THESIS_KT_RATIO, normal_stiffness_damping, particle_mass

requires_liggghts = pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts not installed")

D = 5e-4  # grain diameter [m], as in the collision scenes
R = D / 2
MASS = particle_mass(D, 2500.0)
T_C = 1e-5  # contact time [s]


def scene(name: str, *overrides: str) -> Scene:
    """A scene of workflows/scenes with ``dotted.key=value`` overrides."""
    return load_scene(SCENES / f"{name}.toml", list(overrides))


def law(e_n: float, m_eff: float, mu: float = 0.0, t_c: float = T_C, kt_ratio: float = THESIS_KT_RATIO) -> PairLaw:
    """hooke/stiffness parameters giving e_n and t_c on the reduced mass m_eff (friction if µ > 0)."""
    kn, gamma = normal_stiffness_damping(m_eff, e_n, t_c)
    return PairLaw(kn, kt_ratio * kn, gamma / m_eff, 0.0, mu, mu > 0)


def wall_impact(e_n: float, dt: float, v_normal: float = 0.2, v_tangential: float = 0.0, mu: float = 0.0,
                phase: float = 0.0, rotation: bool = False) -> DemSystem:
    """One grain approaching the plane z = 0 from a gap of t_c/4 × v_n (+ ``phase`` × v_n dt)."""
    gap = 0.25 * T_C * v_normal + phase * v_normal * dt
    pair = law(e_n, MASS, mu)
    return DemSystem(x=np.array([[0.0, 0.0, R + gap]]), v=np.array([[v_tangential, 0.0, -v_normal]]), radius=R,
                     mass=MASS, grain_grain=pair, grain_wall=pair, dt=dt, skin=D / 4,
                     walls=[Wall.plane(2, 0.0)], rotation=rotation)


def pair_impact(e_n: float, dt: float, closing_speed: float = 0.2, phase: float = 0.0) -> DemSystem:
    """Two grains head-on along z, closing at ``closing_speed``."""
    gap = 0.25 * T_C * closing_speed + phase * closing_speed * dt
    pair = law(e_n, MASS / 2)
    return DemSystem(x=np.array([[0.0, 0.0, -(R + gap / 2)], [0.0, 0.0, R + gap / 2]]),
                     v=np.array([[0.0, 0.0, closing_speed / 2], [0.0, 0.0, -closing_speed / 2]]), radius=R,
                     mass=MASS, grain_grain=pair, grain_wall=pair, dt=dt, skin=D / 4)


def steps_through(system: DemSystem, speed: float) -> int:
    """Steps covering the approach gap and 1.5 t_c."""
    gap = float(np.max(system.x[:, 2]) - R) if system.x.shape[0] == 1 else float(np.ptp(system.x[:, 2]) - D)
    return math.ceil((gap / speed + 1.5 * T_C) / system.dt)


def floor_grain(position, mu: float = 0.5) -> DemSystem:
    """One grain at rest at ``position`` above the open floor of silo_small, gravity, friction, rotation."""
    geo = scene("silo_small_native").geometry
    levels = silo_levels(geo, D, 1500, 0.6, 1.0)
    pair = law(0.885, MASS, mu, t_c=2e-4)
    return DemSystem(x=np.array([position], dtype=float), v=np.zeros((1, 3)), radius=R, mass=MASS,
                     grain_grain=pair, grain_wall=pair, dt=4e-6, skin=D / 4, walls=silo_walls(geo, levels),
                     hole=orifice_bounds(geo), gravity=(0.0, 0.0, -9.81), rotation=True)
