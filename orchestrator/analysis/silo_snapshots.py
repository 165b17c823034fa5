"""Per-snapshot reductions of a discharging silo, combined over a time window afterwards.

A run's steady window is known only once the run is over (it comes from Q(t)), but its snapshots
can be reduced while the solver is still writing them. Each snapshot is reduced once, as it
arrives, to what the silo analysis needs — the packing fraction in the slab above the orifice,
the coarse-grained velocity sums at each profile height and, on a sample, the grain overlaps —
and :meth:`SiloSnapshotSeries.window` combines those of any time window. Memory: two
heights × x-grid arrays per snapshot (≈ 11 kB for 7 heights and 100 points), where the snapshot
itself holds about 50 bytes per grain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrator.analysis.overlaps import grain_overlaps
from orchestrator.analysis.packing import slab_packing_fraction
from orchestrator.analysis.profiles import average_profile, profile_sums


@dataclass(frozen=True)
class SiloProbe:
    """What to measure on each snapshot (SI units; heights above the orifice plane z = 0)."""

    orifice: tuple[float, float, float, float]  # footprint x0, x1, y0, y1 of the packing slab [m]
    slab_height: float  # the packing slab is 0 < z < slab_height [m]
    heights: NDArray[np.float64]  # profile heights z_k [m]
    x_grid: NDArray[np.float64]  # profile abscissae [m]
    band: float  # slab thickness around each z_k [m]
    kernel: float  # Gaussian standard deviation in x [m]
    packing: bool = True
    profiles: bool = True
    overlap_every: int = 1  # overlaps on every n-th snapshot (the neighbour search is the costly step)
    # (x, y) of a vertical axis: profiles are then v_z(r) in the distance r from it (a cylinder's
    # axisymmetric flow), x_grid holding r [m]; None: v_z(x) over all y
    axis: Optional[tuple[float, float]] = None


@dataclass(frozen=True)
class WindowSummary:
    """The snapshots of one time window, combined."""

    times: NDArray[np.float64]  # of the snapshots in the window [s]
    packing: NDArray[np.float64]  # φ above the orifice at those times (empty if not measured)
    profiles: Optional[NDArray[np.float64]]  # time-averaged v̄_z(x) [m/s], (heights, x); None if not measured
    overlap_mean: NDArray[np.float64]  # mean grain–grain overlap of each sampled snapshot [m]
    overlap_max: NDArray[np.float64]  # largest overlap of each sampled snapshot [m]

    @property
    def snapshots(self) -> int:
        return int(self.times.size)


@dataclass
class SiloSnapshotSeries:
    """The reductions of every snapshot added so far, in the order they were added."""

    probe: SiloProbe
    times: list[float] = field(default_factory=list)
    _packing: list[float] = field(default_factory=list)
    _weighted_v: list[NDArray[np.float64]] = field(default_factory=list)
    _weight: list[NDArray[np.float64]] = field(default_factory=list)
    _overlaps: list[tuple[int, float, float]] = field(default_factory=list)  # (snapshot index, mean, max)

    def add(self, time: float, x: ArrayLike, y: ArrayLike, z: ArrayLike, vz: Optional[ArrayLike] = None,
            radius: Optional[ArrayLike] = None) -> None:
        """Reduce one snapshot at ``time`` [s]: positions [m], v_z [m/s], radii [m] (None: not dumped)."""
        probe = self.probe
        index = len(self.times)
        self.times.append(time)
        if radius is not None and probe.overlap_every and index % probe.overlap_every == 0:
            found = grain_overlaps(x, y, z, radius)
            self._overlaps.append((index, found.mean, found.max))
        if probe.packing:
            if radius is None:
                raise ValueError("the orifice packing fraction needs the grains' radii")
            self._packing.append(slab_packing_fraction(x, y, z, radius, probe.orifice, 0.0, probe.slab_height))
        if probe.profiles:
            if vz is None:
                raise ValueError("velocity profiles need the grains' v_z")
            mass = np.asarray(radius) ** 3 if radius is not None else 1.0  # one density: m ∝ R³
            across = np.asarray(x, dtype=float)
            if probe.axis is not None:
                across = np.hypot(across - probe.axis[0], np.asarray(y, dtype=float) - probe.axis[1])
            weighted_v, weight = profile_sums(probe.heights, probe.x_grid, probe.band, probe.kernel, across, z, vz,
                                              mass)
            self._weighted_v.append(weighted_v)
            self._weight.append(weight)

    @property
    def snapshots(self) -> int:
        return len(self.times)

    def window(self, start: float = -math.inf, end: float = math.inf) -> WindowSummary:
        """The snapshots with start <= t <= end [s], combined."""
        times = np.asarray(self.times, dtype=float)
        inside = (times >= start) & (times <= end)
        profiles = None
        if self.probe.profiles:
            picked = np.flatnonzero(inside)
            shape = (self.probe.heights.size, self.probe.x_grid.size)
            weighted_v = sum((self._weighted_v[i] for i in picked), np.zeros(shape))
            weight = sum((self._weight[i] for i in picked), np.zeros(shape))
            profiles = average_profile(weighted_v, weight)
        sampled = [(mean, largest) for i, mean, largest in self._overlaps if inside[i]]
        overlap = np.array(sampled, dtype=float).reshape(-1, 2)
        packing = np.asarray(self._packing, dtype=float)[inside] if self.probe.packing else np.empty(0)
        return WindowSummary(times[inside], packing, profiles, overlap[:, 0], overlap[:, 1])
