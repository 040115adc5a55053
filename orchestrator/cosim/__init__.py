"""The co-simulation: the system's wiring, the fmpy master, the monolithic reference, stepping from Python, saved states."""
