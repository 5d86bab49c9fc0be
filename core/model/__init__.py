"""The problem: validated parameters, the paper's energy model (eqs 1-7), scenarios and the GTSPLIB reader."""
