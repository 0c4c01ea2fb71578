"""Plumbing: the compile cache (``jit``), the package's data folders (``resources``), atomic outputs (``outputs``)."""
