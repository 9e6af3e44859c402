"""Results: what leaves a run (tuned gains, their check on a second simulator, exports)."""
