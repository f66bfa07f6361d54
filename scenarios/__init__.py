"""firebench.scenarios: missions, scoring, reports and the ``firebench`` command line.

Ties ``scenes``, ``sensors`` and ``fusion`` together. For now it runs the paper's mission on
synthetic readings (:mod:`scenarios.fusion_demo`) and the fuser's benchmark.
"""

from scenarios.fusion_demo import DemoConfig, run_demo
from scenarios.synthetic import FireDisk, fire_cells, render_segmentation, simulate_fire_sensor

__all__ = [
    "DemoConfig",
    "FireDisk",
    "fire_cells",
    "render_segmentation",
    "run_demo",
    "simulate_fire_sensor",
]
