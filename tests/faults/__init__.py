"""Faults: failing writes, signals, concurrent runs, damaged checkpoints."""
