"""Monte Carlo campaigns (`hsv campaign`): thousands of dispersed flights on a Dask cluster.

spec (the TOML: base scenario, runs, seed, dispersions, criteria) -> derive (each run's exact scenario
from spec, seed and run index; everything checked before any run) -> engine (embedded LocalCluster or
an existing cluster) -> task (one flight on a worker: metrics, decimated history) -> store (one
atomic Parquet part a run, compacted, deduplicated by run index) -> report (pass rates with Wilson
intervals, worst runs with their re-fly TOML and command, PNGs). orchestrate ties them together.
"""
