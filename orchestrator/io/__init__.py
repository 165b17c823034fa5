"""I/O helpers: atomic writes, run directories and manifests, solver output readers."""
