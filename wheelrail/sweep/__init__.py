"""Parameter studies on Dask distributed: sweep files, the case runner and executor (shared
with the report), the resumable results store, heat maps."""
