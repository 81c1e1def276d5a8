"""Studies over many runs: jobs on local cores or Dask, one resumable store, sweeps, experiments."""
