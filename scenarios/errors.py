"""Which exceptions mean bad input or a bad environment (exit 2) rather than a defect (3).

Every package raises its own input error (they are all ``ValueError``s naming the file, the
field and the reason); this module is the one list of them, used by the command line and
by the campaigns to classify a failed run.
"""

from __future__ import annotations


class EnvironmentProblem(ValueError):
    """A bad environment variable or missing system piece (exit 2)."""


def input_error_types() -> tuple[type[BaseException], ...]:
    """The exceptions that mean bad input or a bad environment (exit 2)."""
    from fusion.errors import FusionInputError
    from scenarios.output import OutputError
    from scenarios.plugins import PluginError
    from scenarios.spec import ScenarioError
    from scenarios.strict_yaml import YamlInputError
    from sensors.errors import SensorError

    errors: tuple[type[BaseException], ...] = (
        ScenarioError,
        OutputError,
        PluginError,
        YamlInputError,
        SensorError,
        FusionInputError,
        EnvironmentProblem,
    )
    try:  # imports mujoco: never let that fail while an exception is being handled
        from scenes.render import RenderingUnavailable
    except Exception:
        return errors
    return (*errors, RenderingUnavailable)


class RunFailure(str):
    """The message of a campaign run that raised (``"Type: message"``), with its class.

    ``input_error`` is True when the exception was one of :func:`input_error_types` (a seed
    whose input is bad, e.g. a fire that lands on water), False for a defect.
    """

    input_error: bool

    def __new__(cls, exc: BaseException) -> RunFailure:
        """The failure of ``exc``, classified."""
        text = f"{type(exc).__name__}: {exc}"
        self = super().__new__(cls, text if len(text) <= 500 else text[:497] + "...")
        self.input_error = isinstance(exc, input_error_types())
        return self

    def __reduce__(self):
        """Pickle and copy as the text and the class, not as a bare ``str``."""
        return (_restore_failure, (str(self), self.input_error))


def _restore_failure(text: str, input_error: bool) -> RunFailure:
    self = str.__new__(RunFailure, text)
    self.input_error = input_error
    return self
