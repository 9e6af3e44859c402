"""Tests of :mod:`armtune.results`."""
