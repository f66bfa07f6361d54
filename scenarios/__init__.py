"""firebench.scenarios: missions, scoring, reports and the ``firebench`` command line.

The only package that ties ``scenes``, ``sensors`` and ``fusion`` together. A scenario file
(:mod:`scenarios.spec`, the bundled ones listed by :func:`scenarios.runner.bundled`) is flown
end to end by :mod:`scenarios.mission`: the MuJoCo world rendered offscreen into IR and
visual frames and ray-cast for the UV detector, the frames segmented, the readings sent over
a simulated network to the grid fuser, the alarms dispatching the confirmer. The run is
scored against the world's ground truth (:mod:`scenarios.scoring`) and reported
(:mod:`scenarios.report`); :mod:`scenarios.sweep` and :mod:`scenarios.verify` run many seeds
on Dask, the second checking the scenario's claims over seeds; :mod:`scenarios.correlation`
measures how correlated the cameras' successive frames are as evidence. :mod:`scenarios.fusion_demo`
is the paper's mission on synthetic readings (no rendering), for the fuser alone.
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
