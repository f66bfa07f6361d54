"""firebench.scenes: the simulated world (terrain, fires, distractors, helicopters, ground truth).

Built with ``mujoco.MjSpec``; see the project README for the layer's role. Its contents arrive
with the scenes issue; until then the package holds no public names.
"""

__all__: list[str] = []
