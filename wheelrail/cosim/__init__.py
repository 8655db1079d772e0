"""The co-simulation core: FMI input semantics of a component, the Subsystem interface and
the in-process backend, coupling schemes, interface updates, convergence, the master and the
coupled system.  It imports only the physics and wheelrail's foundation; every FMU carries it."""
