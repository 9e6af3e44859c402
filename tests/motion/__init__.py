"""Tests of :mod:`armtune.motion`."""
