"""Episode datasets: conditions drawn from a seed, episodes run in parallel, Parquet rows.

- :mod:`pushlab.analysis.dataset.schema`: the row layout (per-tick arrays + labels), built from an episode.
- :mod:`pushlab.analysis.dataset.conditions`: the trials a (kind, seed, count) draws.
- :mod:`pushlab.analysis.dataset.labels`: the region label rule.
- :mod:`pushlab.analysis.dataset.store`: Parquet files, manifest, atomic writes, resume, CSV export.
- :mod:`pushlab.analysis.dataset.generate`: the local process pool and the dask.distributed runner.
"""
