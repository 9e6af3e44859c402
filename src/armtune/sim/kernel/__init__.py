"""The compiled kernel: the template (:mod:`~armtune.sim.kernel.template`), the dynamics generated
for a chain (:mod:`~armtune.sim.kernel.codegen`), the argument bundles
(:mod:`~armtune.sim.kernel.bundles`) and the cache that builds and loads it
(:mod:`~armtune.sim.kernel.loader`); beside it the joint-PD law evaluated at every RK4 stage
(:mod:`~armtune.sim.kernel.stage_pd`), the work a physics engine's actuators do.

The templates are never imported as a module: the loader writes a copy specialised to a chain and a
feature set into the cache folder and imports that.
"""

from armtune.sim.kernel.codegen import generate_dynamics
from armtune.sim.kernel.loader import (
    ALL_FEATURES,
    FEATURES,
    STAGE_PD,
    cache_dir,
    feature_code,
    kernel_source,
    load_kernel,
    load_stage_pd,
)

__all__ = [
    "ALL_FEATURES",
    "FEATURES",
    "STAGE_PD",
    "cache_dir",
    "feature_code",
    "generate_dynamics",
    "kernel_source",
    "load_kernel",
    "load_stage_pd",
]
