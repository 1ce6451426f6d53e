"""
Offline precompute: hull + mass + modes -> generalized matrices + hydrodynamic database.

This is the only layer that imports Capytaine (in :mod:`.bem`, lazily).
"""
