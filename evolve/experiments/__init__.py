"""Packaged experiment files (TOML, docs/evolution.md "Experiment files"): ``paper.toml`` is what ``khepera evolve``
runs without ``--experiment``; ``khepera evolve --experiment NAME`` runs any of them by name."""
