"""The model: scenarios (Enum choices, built-ins, scenario, vehicle and profile files), the
scenario <-> FMU-parameter mapping, and how a scenario becomes physics.  Every FMU carries it."""
