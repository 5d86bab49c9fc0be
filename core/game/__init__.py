"""The Stackelberg game of the two partners, its snapshots and commands, the local search and the
reference."""
