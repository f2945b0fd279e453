"""Built-in scenarios as TOML data: one file per plant, one table per scenario (see furuta_bench.sim.scenarios)."""
