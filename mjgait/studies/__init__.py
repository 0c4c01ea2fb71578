"""Studies: study files, continuation sweeps and grids, the discussion's swing experiments, figures."""
