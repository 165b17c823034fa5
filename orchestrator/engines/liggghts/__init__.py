"""LIGGGHTS 3.8.0 engine: decks from templates, STL meshes, subprocess runner, silo analysis."""

from orchestrator.engines.liggghts.engine import LiggghtsEngine

__all__ = ["LiggghtsEngine"]
