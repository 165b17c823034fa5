"""What a scene simulates (effects) and what it asks to see (outputs).

Engines build only what a scene names. Each output lists the effects it needs and the geometry
kinds it makes sense for; a scene that asks for an output without its effects is refused before
any solver starts (e.g. a Janssen fit without wall friction has nothing to fit).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Effect(str, Enum):
    """Physical ingredients a scene may switch on."""

    GRAVITY = "gravity"
    FRICTION = "friction"  # grain–grain Coulomb friction, hence tangential history
    WALL_FRICTION = "wall_friction"
    ROTATION = "rotation"  # integrate angular velocity (torques from tangential forces)
    ROLLING_FRICTION = "rolling_friction"
    RECYCLING = "recycling"  # grains leaving through the orifice re-enter at the top (§3.3)
    INERTIA = "inertia"  # continuum: ρ Du/Dt in the momentum balance
    TRANSIENT = "transient"  # continuum: time loop instead of a steady solve
    HYDROSTATIC_PRESSURE = "hydrostatic_pressure"  # continuum: P = P0 + ρ g (H - y)


class Output(str, Enum):
    """Results a scene may request; dumps and post-processing are limited to these."""

    FLOW_RATE = "flow_rate"
    ORIFICE_PACKING = "orifice_packing"
    VELOCITY_PROFILES = "velocity_profiles"
    JANSSEN_STRESS = "janssen_stress"
    PARTICLES_VTK = "particles_vtk"
    COLLISION = "collision"
    PROFILE = "profile"
    FIELDS = "fields"


@dataclass(frozen=True)
class OutputRule:
    """Which effects an output needs and which geometry kinds it applies to."""

    needs: frozenset[Effect]
    geometries: frozenset[str]
    why: str


#: Every silo shape (geometry kinds with an orifice and a discharge).
SILO_KINDS = frozenset({"silo", "silo_cylinder", "hopper_wedge"})

OUTPUT_RULES: dict[Output, OutputRule] = {
    Output.FLOW_RATE: OutputRule(
        frozenset({Effect.GRAVITY}), SILO_KINDS, "discharge is driven by gravity"
    ),
    Output.ORIFICE_PACKING: OutputRule(frozenset(), SILO_KINDS, ""),
    # v_z(x) across the orifice (box, wedge), v_z(r) from the axis (cylinder)
    Output.VELOCITY_PROFILES: OutputRule(
        frozenset({Effect.GRAVITY}), SILO_KINDS, "profiles are taken during discharge"
    ),
    Output.JANSSEN_STRESS: OutputRule(
        frozenset({Effect.GRAVITY, Effect.WALL_FRICTION}),
        frozenset({"silo"}),
        "Janssen's screening comes from wall friction carrying the weight",
    ),
    Output.PARTICLES_VTK: OutputRule(frozenset(), SILO_KINDS | {"collision"}, ""),
    Output.COLLISION: OutputRule(frozenset(), frozenset({"collision"}), ""),
    Output.PROFILE: OutputRule(frozenset(), frozenset({"channel"}), ""),
    Output.FIELDS: OutputRule(frozenset(), frozenset({"channel"}), ""),
}

#: Effects each geometry kind can use at all; others are refused rather than ignored.
_SILO_EFFECTS = frozenset(
    {
        Effect.GRAVITY,
        Effect.FRICTION,
        Effect.WALL_FRICTION,
        Effect.ROTATION,
        Effect.ROLLING_FRICTION,
        Effect.RECYCLING,
    }
)
GEOMETRY_EFFECTS: dict[str, frozenset[Effect]] = {
    **{kind: _SILO_EFFECTS for kind in sorted(SILO_KINDS)},
    "collision": frozenset({Effect.GRAVITY, Effect.FRICTION, Effect.ROTATION}),
    "channel": frozenset(
        {Effect.GRAVITY, Effect.INERTIA, Effect.TRANSIENT, Effect.HYDROSTATIC_PRESSURE}
    ),
}

#: Effects that only make sense together with another one.
EFFECT_NEEDS: dict[Effect, frozenset[Effect]] = {
    Effect.ROLLING_FRICTION: frozenset({Effect.ROTATION}),
    Effect.RECYCLING: frozenset({Effect.GRAVITY}),
    Effect.HYDROSTATIC_PRESSURE: frozenset({Effect.GRAVITY}),
    Effect.INERTIA: frozenset({Effect.TRANSIENT}),
}


def rule_violations(geometry_kind: str, effects: set[Effect], outputs: set[Output]) -> list[str]:
    """Every effect/output combination the scene cannot have.

    Parameters
    ----------
    geometry_kind : str
        ``silo``, ``collision`` or ``channel``.
    effects : set of Effect
        What the scene simulates.
    outputs : set of Output
        What it asks for.

    Returns
    -------
    list of str
        One message per problem, each starting with ``effects:`` or ``outputs:``; empty if fine.
    """
    problems: list[str] = []
    allowed = GEOMETRY_EFFECTS[geometry_kind]
    for effect in sorted(effects - allowed, key=lambda e: e.value):
        problems.append(
            f"effects: '{effect.value}' does not apply to a {geometry_kind} geometry "
            f"(allowed: {', '.join(sorted(e.value for e in allowed))})"
        )
    for effect in sorted(effects, key=lambda e: e.value):
        missing = EFFECT_NEEDS.get(effect, frozenset()) - effects
        if missing:
            problems.append(
                f"effects: '{effect.value}' needs {', '.join(sorted(m.value for m in missing))} "
                "in effects as well"
            )
    for output in sorted(outputs, key=lambda o: o.value):
        rule = OUTPUT_RULES[output]
        if geometry_kind not in rule.geometries:
            problems.append(
                f"outputs: '{output.value}' does not apply to a {geometry_kind} geometry "
                f"(it applies to: {', '.join(sorted(rule.geometries))})"
            )
            continue
        missing = rule.needs - effects
        if missing:
            problems.append(
                f"outputs: '{output.value}' needs the effect(s) "
                f"{', '.join(sorted(m.value for m in missing))}"
                + (f" ({rule.why})" if rule.why else "")
            )
    return problems
