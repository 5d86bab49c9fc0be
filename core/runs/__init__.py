"""Persistent runs: the recorder (config, history, best route, checkpoints) and checkpoint files."""
