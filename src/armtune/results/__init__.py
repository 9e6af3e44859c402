"""Results folders: running experiments into them (:mod:`~armtune.results.runner`, the manifest and
resume; :mod:`~armtune.results.lock`, one run per folder), their headline tables
(:mod:`~armtune.results.summary`), the offline HTML report (:mod:`~armtune.results.report`) and the
arm's animation (:mod:`~armtune.results.animate`); and what leaves a run: your own arm tuned from one
file (:mod:`~armtune.results.tunefile`, ``gains.json``), the tuned controllers on a second simulator
(:mod:`~armtune.results.validate` over :mod:`~armtune.results.mujoco_loop`) and their export to
ros2_control, MJCF and JSON (:mod:`~armtune.results.export`).

The names are imported on first use, so that importing one module (the runner, from the command line)
does not pull in the report's and the animation's dependencies.
"""

from __future__ import annotations

import importlib
from typing import Any

_MODULES = {
    "DEPENDENCIES": "armtune.results.runner",
    "export_results": "armtune.results.export",
    "tune_file": "armtune.results.tunefile",
    "tuned_controllers": "armtune.results.validate",
    "validate_results": "armtune.results.validate",
    "ExperimentOutcome": "armtune.results.runner",
    "FolderLock": "armtune.results.lock",
    "Headline": "armtune.results.summary",
    "MAX_CSV_ROWS": "armtune.results.report",
    "PAPER_ALGORITHMS": "armtune.results.summary",
    "ReproduceOutcome": "armtune.results.runner",
    "StepProgress": "armtune.results.runner",
    "Summary": "armtune.results.summary",
    "animate_results": "armtune.results.animate",
    "build_report": "armtune.results.report",
    "build_report_if_available": "armtune.results.runner",
    "dependency_versions": "armtune.results.runner",
    "fmt": "armtune.results.summary",
    "git_state": "armtune.results.runner",
    "ilc_summary": "armtune.results.summary",
    "kernel_cache": "armtune.results.runner",
    "link_meshes": "armtune.results.animate",
    "machine": "armtune.results.runner",
    "montecarlo_summary": "armtune.results.summary",
    "montecarlo_v2_summary": "armtune.results.summary",
    "read_manifest": "armtune.results.runner",
    "reproduce": "armtune.results.runner",
    "run_animation": "armtune.results.animate",
    "run_config": "armtune.results.runner",
    "summary_markdown": "armtune.results.summary",
    "table1_summary": "armtune.results.summary",
    "table4_summary": "armtune.results.summary",
    "table4_v2_summary": "armtune.results.summary",
    "tuners_summary": "armtune.results.summary",
}

__all__ = sorted(_MODULES)


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        return getattr(importlib.import_module(_MODULES[name]), name)
    raise AttributeError(f"module 'armtune.results' has no attribute {name!r}")
