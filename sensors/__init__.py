"""firebench.sensors: synthetic visual, IR and UV sensors, segmentation and calibration.

Consumes ``scenes``; produces the binary readings that ``fusion`` takes. Its contents arrive
with the sensors issue; until then the package holds no public names.
"""

__all__: list[str] = []
