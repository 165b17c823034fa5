"""Engine-agnostic analysis: pure functions from particle records and sampled profiles to metrics.

Silo and collision (shared by the DEM engines):

- :mod:`.silo`: the metrics, tables and figures of one silo discharge, from any DEM engine's
  flow table and snapshots (the one path both DEM engines take; its docstring is the contract);
- :mod:`.discharge`: Q(t) from cumulative counts and the steady window (MSER);
- :mod:`.precision`: Q with its 95 % CI by batch means sized by the correlation time (how
  precisely Q is known; when a run may stop);
- :mod:`.packing`: exact sphere–slab volumes, packing fraction above the orifice;
- :mod:`.profiles`: coarse-grained v_z(x) at heights z and the kinematic-model b(z);
- :mod:`.silo_snapshots`: per-snapshot reductions of a discharge, combined over the steady window;
- :mod:`.overlaps`: grain–grain overlaps of a snapshot (is the contact stiff enough?);
- :mod:`.janssen`: wall stress σw(z) and the load balance of a settled column;
- :mod:`.collision`: restitution and contact time of a binary collision, and its metrics;

- :mod:`.figures`: the PNG figures of one silo run (thesis Figs 3.7–3.18 style).

Channels (FEM, DEM or theory alike):

- :mod:`.channel`: diagnostics of sampled velocity profiles: relative L² error, static height,
  plug half-width, peak-to-mean, plug fraction, Λ_c from the shear stress.
"""
