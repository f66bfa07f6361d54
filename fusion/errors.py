"""Error types of the fusion layer.

One family, one type: every invalid input to the fuser raises :class:`FusionInputError`
(a ``ValueError``) whose message names the offending field and value. The grid is validated
before anything is written, so a raised error always leaves the grid exactly as it was.
"""

from __future__ import annotations


class FusionInputError(ValueError):
    """An input to the fuser (pose, covariance, image, probability, time) is invalid."""


class GridFileError(FusionInputError):
    """A saved grid file is missing, unreadable or inconsistent."""
