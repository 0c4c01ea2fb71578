"""Periodic gaits of any engine: Newton shooting, Floquet multipliers, continuation, measures."""
