"""Studies over many runs: sweeps on Dask, the convergence study, the cross-host study, Gymnasium environments."""
