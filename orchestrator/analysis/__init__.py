"""Engine-agnostic analysis: pure functions from particle records and sampled profiles to metrics.

Silo and collision (shared by the DEM engines):

- :mod:`.silo`: the metrics, tables and figures of one silo discharge, from any DEM engine's
  flow table and snapshots;
- :mod:`.discharge`: Q(t) from cumulative counts, the steady window, Q with a 95 % CI;
- :mod:`.packing`: exact sphere–slab volumes, packing fraction above the orifice;
- :mod:`.profiles`: coarse-grained v_z(x) at heights z and the kinematic-model b(z);
- :mod:`.silo_snapshots`: per-snapshot reductions of a discharge, combined over the steady window;
- :mod:`.overlaps`: grain–grain overlaps of a snapshot (is the contact stiff enough?);
- :mod:`.janssen`: wall stress σw(z) and the load balance of a settled column;
- :mod:`.collision`: restitution and contact time of a binary collision;
- :mod:`.figures`: the PNG figures of one silo run (thesis Figs 3.7–3.18 style).

Channels (FEM, DEM or theory alike):

- :mod:`.channel`: diagnostics of sampled velocity profiles (errors, static height, plug width).
"""
