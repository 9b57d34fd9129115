"""Many runs of an experiment on Dask: parameter studies, controller comparisons, protocols."""
