"""grainflow's native soft-sphere DEM engine (numba kernels, LIGGGHTS ``hooke/stiffness`` law)."""

from orchestrator.engines.native.engine import NativeEngine

__all__ = ["NativeEngine"]
