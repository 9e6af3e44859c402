"""Plots of armtune's results, written to files.

The modules in this package are the only ones in armtune that import matplotlib; they use its
object-oriented API on the Agg canvas, so they run headless and never touch pyplot's global state.
"""
