"""``python -m orchestrator.cli.main`` runs the same command line as ``grainflow``."""

from orchestrator.cli import main

if __name__ == "__main__":
    main()
