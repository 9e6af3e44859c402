"""Experiments that reproduce the paper's tables and figures, each a thin, versioned layer over the library.

``table1`` (``table1-v1``): the optimisers on the four engineering problems (the paper's Table 1).
"""
