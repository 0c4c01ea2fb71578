"""The machinery of studies: study files, continuation branches and grids, the runner, its journal,
executors (local processes or Dask), result tables, held targets and the study figures."""
