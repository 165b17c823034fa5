"""grainflow: orchestration of LIGGGHTS (DEM) and DOLFINx (µ(I) FEM) for dense granular flow."""

__version__ = "0.1.0"
