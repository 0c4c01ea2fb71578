"""The walker itself, engine-independent: geometry, sole, Poincare section, results."""
