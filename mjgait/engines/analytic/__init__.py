"""The exact hybrid model of the walker (the TMT method): dynamics, integrator, engine."""
