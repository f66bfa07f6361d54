"""firebench.scenes: the simulated world (terrain, fires, distractors, helicopters, ground truth).

Built with ``mujoco.MjSpec``, one builder per entity. So far: terrain from DEMs
(:mod:`scenes.terrain`).
"""

from scenes.terrain import (
    Terrain,
    TerrainError,
    add_heightfield,
    fractal_terrain,
    jacksboro_terrain,
    load_dem,
)

__all__ = [
    "Terrain",
    "TerrainError",
    "add_heightfield",
    "fractal_terrain",
    "jacksboro_terrain",
    "load_dem",
]
