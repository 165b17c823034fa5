"""Engines by name. Each lives in its own subpackage and is imported only when used, so a
machine without DOLFINx can still run LIGGGHTS scenes (and the other way round)."""

from __future__ import annotations

import importlib

from orchestrator.engines.base import Engine, RunOptions
from orchestrator.errors import InputError

#: engine name → "module:class"; a new engine is one line here.
REGISTRY: dict[str, str] = {
    "liggghts": "orchestrator.engines.liggghts:LiggghtsEngine",
    "native": "orchestrator.engines.native:NativeEngine",
    "fenicsx": "orchestrator.engines.fenicsx:FenicsxEngine",
    "analytic": "orchestrator.engines.analytic:AnalyticEngine",
}


def get_engine(name: str) -> Engine:
    """Instantiate the engine called ``name``."""
    if name not in REGISTRY:
        raise InputError(
            f"engine = '{name}': not available in this version (available: {', '.join(REGISTRY)})"
        )
    module_name, _, class_name = REGISTRY[name].partition(":")
    return getattr(importlib.import_module(module_name), class_name)()


__all__ = ["Engine", "REGISTRY", "RunOptions", "get_engine"]
