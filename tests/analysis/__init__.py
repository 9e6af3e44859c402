"""Tests of :mod:`armtune.analysis`."""
