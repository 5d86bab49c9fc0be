"""Workflows that train the learners across instances: pretraining the attention NOP against the
reference."""
