"""Tests of :mod:`armtune.tuning`."""
