"""Persistent runs: the recorder (config, history, best route, checkpoints), checkpoint files, atomic
writes."""
