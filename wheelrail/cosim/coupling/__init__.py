"""Coupling of two subsystems: schemes, interface updates, convergence measures."""
