"""Engine-agnostic analysis: pure functions from particle records to metrics (shared by DEM engines).

- :mod:`.discharge`: Q(t) from cumulative counts, the steady window, Q with a 95 % CI;
- :mod:`.packing`: exact sphere–slab volumes, packing fraction above the orifice;
- :mod:`.profiles`: coarse-grained v_z(x) at heights z and the kinematic-model b(z);
- :mod:`.collision`: restitution and contact time of a binary collision;
- :mod:`.channel`: channel velocity profiles (any engine): relative L² error, static height,
  plug half-width, peak-to-mean, plug fraction, Λ_c from the shear stress;
- :mod:`.figures`: the PNG figures of one silo run (thesis Figs 3.7–3.18 style).
"""
