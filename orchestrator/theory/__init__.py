"""Closed forms, semi-analytic solutions, silo laws and contact parameters (thesis ch. 2-5).

Pure numpy/scipy: this package imports nothing else from grainflow, so every layer can use it.
Modules: :mod:`.rheology` (µ(I)), :mod:`.couette` (§5.3), :mod:`.poiseuille` (§5.4),
:mod:`.silo` (§3.2, §3.4), :mod:`.contact` (§2.4). Out-of-domain inputs raise :class:`DomainError`.
"""

from .errors import DomainError
from .rheology import GLASS_BEADS, MuIRheology

__all__ = ["DomainError", "GLASS_BEADS", "MuIRheology"]
