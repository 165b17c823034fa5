"""Engine-agnostic analysis: from particle records to metrics, tables and figures (shared by DEM engines).

- :mod:`.silo`: a silo discharge's metrics, tables and figures from an engine's flow table and
  snapshot series (the one path both DEM engines take; its docstring is the contract);
- :mod:`.silo_snapshots`: each particle snapshot reduced as it arrives, combined over a window;
- :mod:`.discharge`: Q(t) from cumulative counts, the steady window, Q with a 95 % CI;
- :mod:`.packing`: exact sphere–slab volumes, packing fraction above the orifice;
- :mod:`.profiles`: coarse-grained v_z(x) at heights z and the kinematic-model b(z);
- :mod:`.precision`: the mean of a correlated series with batch means sized by its correlation
  time (how precisely Q is known; when a run may stop);
- :mod:`.overlaps`: grain–grain overlaps of a snapshot (is the stiffness stiff enough?);
- :mod:`.janssen`: wall stress σw(z) and load balance of a settled column;
- :mod:`.collision`: restitution and contact time of a binary collision, and its metrics;
- :mod:`.channel`: channel velocity profiles (any engine): relative L² error, static height,
  plug half-width, peak-to-mean, plug fraction, Λ_c from the shear stress;
- :mod:`.figures`: the PNG figures of one silo run (thesis Figs 3.7–3.18 style).
"""
