"""Controllers and the fuzzy systems that schedule them."""
