"""Fish footage: synthetic top-view videos of simulated runs (render) and the analysis
of real or synthetic footage (frames -> segment -> midline -> kinematics -> analyze)."""
