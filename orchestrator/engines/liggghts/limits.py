"""What LIGGGHTS can represent: 32-bit step counts and a box it can bin (checked before it runs).

* LIGGGHTS 3.8.0 reads ``run N``, ``thermo N``, dump and print intervals, ``insert_every`` and
  loop counts as 32-bit signed integers: a count above 2^31 - 1 wraps around or is refused
  mid-deck. Every count of the deck is a time span over the time step, so a tiny dt (a stiffness
  of 1e300 N/m gives dt ≈ 1e-155 s) or a long span (settle time, snapshot interval, duration)
  overflows it. A count of a phase whose length grainflow fixes (a recycling chunk ≤ 2 ms, the
  Janssen sampling, a pouring wave, a collision) can only overflow through dt: the field that
  sets dt is named, with the range that keeps dt long enough.
* A binary collision whose grains approach by less than 1e-9 d during the contact is below what
  its trajectory (15 significant digits) resolves.
* LIGGGHTS sorts the grains into neighbour bins of about half the neighbour cutoff, (d + skin)/2,
  over the whole box: a box of 1e300 m asks for more bins than any memory holds (it crashed
  LIGGGHTS). Above MAX_NEIGHBOR_BINS (2^27 bins: 0.5 GB for the bin heads alone) the longest side
  is refused.
"""

from __future__ import annotations

import math
from typing import Optional, Union

from orchestrator.engines.liggghts.deck import (INT32_MAX, SKIN, CollisionSettings, SiloSettings, collision_settings,
                                              silo_settings)
from orchestrator.engines.liggghts.geometry import DOMAIN_DEPTH
from orchestrator.errors import InputError
from orchestrator.scene import SILO_GEOMETRIES, CollisionGeometry, Scene
from orchestrator.scene.derived import dem_contact

#: Neighbour bins LIGGGHTS may allocate over the box.
MAX_NEIGHBOR_BINS = 2**27

_LIMIT = f"LIGGGHTS counts steps in 32-bit integers (at most {INT32_MAX})"


def contact_time_source(scene: Scene) -> tuple[str, float, str, float]:
    """The scene field that sets the contact time t_c, as (path, value, unit, p) with t_c ∝ value^p."""
    mat = scene.material
    if mat.contact_model == "hertz":
        return "material.youngs_modulus", mat.youngs_modulus, "Pa", -0.4  # Hertz t_c ∝ E^(-2/5)
    if mat.stiffness is not None:
        return "material.stiffness", mat.stiffness, "N/m", -0.5  # t_c = π / sqrt(k/m - γ²/4) ∝ k^(-1/2)
    return "material.contact_time", mat.contact_time, "s", 1.0


def time_step_source(scene: Scene) -> tuple[str, float, str, float]:
    """The scene field that sets the DEM time step, as (path, value, unit, p) with dt ∝ value^p."""
    if scene.numerics.time_step is not None:
        return "numerics.time_step", scene.numerics.time_step, "s", 1.0
    return contact_time_source(scene)


def _bound(value: float, p: float, factor: float) -> tuple[str, float]:
    """The relation and value of a field ∝^p quantity that must grow by ``factor`` (> 1)."""
    return ("≥" if p > 0 else "≤"), value * factor ** (1.0 / p)


def _time_step_error(scene: Scene, dt: float, what: str, count: int) -> InputError:
    """The error for ``count`` steps of ``what``, a phase of fixed length: dt must grow by count/INT32_MAX."""
    path, value, unit, p = time_step_source(scene)
    relation, bound = _bound(value, p, count / INT32_MAX)
    via = "" if path == "numerics.time_step" else " (dt = numerics.time_step_fraction × t_c)"
    return InputError(f"{path} = {value:g} {unit}: the time step dt = {dt:.3g} s{via} makes {what} {count:.3g} "
                      f"steps; {_LIMIT}: allowed {path} {relation} {bound:.6g} {unit}")


def _span_error(path: str, value: float, dt: float, what: str, count: int) -> InputError:
    """The error for ``count`` steps of ``what``, proportional to the field ``path`` = ``value`` [s]."""
    return InputError(f"{path} = {value:g} s: {what} would be {count:.3g} steps of dt = {dt:.3g} s; {_LIMIT}: "
                      f"allowed {path} ≤ {value * INT32_MAX / count:.6g} s with this time step")


def check_step_counts(scene: Scene, settings: Union[SiloSettings, CollisionSettings]) -> None:
    """Refuse a deck with a step or loop count LIGGGHTS cannot hold.

    Raises
    ------
    InputError
        Naming the field (the time step's source, or the time span), its value and allowed range.
    """
    dt = settings.common.contact.time_step
    if isinstance(settings, CollisionSettings):
        fixed = [("the collision", settings.steps)]
        spans: list[tuple[str, float, str, int]] = []
    else:
        fixed = [("a recycling chunk", settings.chunk_steps), ("a pouring wave", settings.wave_steps)]
        if settings.janssen:
            fixed.append(("the Janssen sampling", settings.janssen_steps))
        numerics = scene.numerics
        spans = [("numerics.settle_time", numerics.settle_time, "the settling", settings.settle_steps),
                 ("numerics.duration", numerics.duration, "the discharge's count interval", settings.flow_every),
                 ("numerics.duration", numerics.duration, "the discharge's chunk loop", settings.cycle_chunks)]
        if settings.dump:
            interval = numerics.output_interval
            path = "numerics.output_interval" if interval is not None else "numerics.duration"
            spans.append((path, interval if interval is not None else numerics.duration, "the snapshot interval",
                          settings.dump_every))
    what, count = max(fixed, key=lambda phase: phase[1])  # the longest phase bounds dt
    if count > INT32_MAX:
        raise _time_step_error(scene, dt, what, count)
    for path, value, what, count in sorted(spans, key=lambda span: -span[3]):  # per field, its largest count
        if count > INT32_MAX:
            raise _span_error(path, value, dt, what, count)


#: A collision's approach during t_c must be resolved by the trajectory's 15 significant digits
#: (and the gap before it by the positions' doubles): at least this fraction of d.
MIN_APPROACH_OVER_D = 1e-9


def check_collision_resolution(scene: Scene) -> None:
    """Refuse a collision whose contact is too short to be seen in the positions.

    Raises
    ------
    InputError
        Naming the field that sets t_c, its value and its allowed range.
    """
    geo = scene.geometry
    if not isinstance(geo, CollisionGeometry):
        return
    contact = dem_contact(scene)
    pair = contact.grain_wall if geo.target == "wall" else contact.grain_grain
    d = scene.material.diameter
    approach = geo.impact_velocity * pair.contact_time
    if approach >= MIN_APPROACH_OVER_D * d:
        return
    path, value, unit, p = contact_time_source(scene)
    relation, bound = _bound(value, p, MIN_APPROACH_OVER_D * d / approach)
    raise InputError(f"{path} = {value:g} {unit}: the contact lasts t_c = {pair.contact_time:.3g} s, in which the "
                     f"grains approach by {approach:.3g} m, below what the trajectory resolves "
                     f"({MIN_APPROACH_OVER_D:g} d): allowed {path} {relation} {bound:.6g} {unit}")


def check_neighbor_bins(scene: Scene) -> None:
    """Refuse a silo box too large for LIGGGHTS's neighbour bins.

    Raises
    ------
    InputError
        Naming the longest side, its value and its allowed maximum given the other two.
    """
    geo = scene.geometry
    if not isinstance(geo, SILO_GEOMETRIES):
        return  # a collision's box is a few diameters
    d = scene.material.diameter
    size = (1.0 + SKIN) * d / 2.0
    below = DOMAIN_DEPTH * d  # the box reaches below the floor to the catch plane
    sides = {"width_x": geo.width_x, "width_y": geo.width_y, "height": geo.height}
    extents = {"width_x": geo.width_x, "width_y": geo.width_y, "height": geo.height + below}
    bins = {name: max(1.0, math.ceil(extent / size)) for name, extent in extents.items()}
    total = math.prod(bins.values())
    if total <= MAX_NEIGHBOR_BINS:
        return
    longest = max(bins, key=lambda name: bins[name])
    others = math.prod(n for name, n in bins.items() if name != longest)
    allowed = math.floor(MAX_NEIGHBOR_BINS / others) * size - (below if longest == "height" else 0.0)
    raise InputError(
        f"geometry.{longest} = {sides[longest]:g} m: LIGGGHTS sorts the grains into neighbour bins of about "
        f"(d + skin)/2 = {size:.3g} m over the whole box, {total:.3g} of them here (at most "
        f"{MAX_NEIGHBOR_BINS:.3g}): allowed geometry.{longest} ≤ {allowed:.6g} m with the other sides as they are"
    )


def check_limits(scene: Scene, np_: int = 1) -> None:
    """Every limit of this module, on the deck ``scene`` would get (built in O(1) of its duration)."""
    check_neighbor_bins(scene)
    check_collision_resolution(scene)
    settings: Optional[Union[SiloSettings, CollisionSettings]] = None
    if isinstance(scene.geometry, CollisionGeometry):
        settings = collision_settings(scene)
    elif isinstance(scene.geometry, SILO_GEOMETRIES):
        settings = silo_settings(scene, np_)
    if settings is not None:
        check_step_counts(scene, settings)
