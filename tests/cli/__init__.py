"""Tests of :mod:`armtune.cli`."""
