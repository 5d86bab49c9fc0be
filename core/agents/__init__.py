"""The learners: Q-networks, replay, the annealed ε schedule, the CHP's choosers and the NOP."""
