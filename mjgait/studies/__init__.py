"""Studies: ``machinery`` (study files, sweeps, grids, runner, journal, tables, figures),
``experiments`` (swing experiments, walk studies, the engine cross-check) and ``report`` (the paper report)."""
