"""Episodes as units of work: the result-folder contract, the suite, sweeps on any executor (serial, process
pool, Dask, Ray), the controller registry and command-line controller specs, goldens and the knife-edge check.
"""
