"""Routing on the model alone: the energy objective of a route, the local search (2-opt, Or-opt, exact
sinks), the sortie search, the PyVRP references and the UAV-vs-sensors ledger. Nothing here learns."""
