"""The one exception and warning hierarchy of relaytune.

Every error derives from :class:`RelayTuneError` *and* from the matching
built-in exception, so callers can catch either (the scikit-learn and
python-control convention). Messages follow one template: the parameter in
backticks, the rule, what was received, and what to do about it.

Examples
--------
>>> from relaytune.exceptions import InvalidParameterError, RelayTuneError
>>> issubclass(InvalidParameterError, ValueError)
True
>>> try:
...     raise InvalidParameterError("`dead_time` must be >= 0 seconds; got -0.5.")
... except RelayTuneError as err:
...     print(err)
`dead_time` must be >= 0 seconds; got -0.5.
>>> from relaytune.exceptions import NotApplicableError
>>> issubclass(NotApplicableError, InvalidParameterError)   # users catch either
True
"""

from __future__ import annotations

__all__ = [
    "DataWarning",
    "ExternalToolError",
    "HardwareError",
    "IdentificationError",
    "InvalidDataError",
    "InvalidParameterError",
    "LimitCycleNotFoundError",
    "ModelFileError",
    "NoCrossoverError",
    "NoisySignalWarning",
    "NotApplicableError",
    "NotFittedError",
    "OutOfDomainWarning",
    "RelayTuneError",
    "RelayTuneWarning",
    "SimulationError",
]


class RelayTuneError(Exception):
    """Base class of every error raised on purpose by relaytune."""


class InvalidParameterError(RelayTuneError, ValueError, TypeError):
    """A parameter or option has a wrong type or a value outside its domain."""


class NotApplicableError(InvalidParameterError):
    """A tuning rule, bound or method does not apply to this model.

    The arguments are well formed, but the model rules them out: a model-based rule on a
    plant of another structure or without dead time, a rule that does not define the
    controller asked for, an Ms or overshoot bound no controller meets. Code that falls
    back on something else for such a model catches this, not the general
    :class:`InvalidParameterError` (which would also hide a wrong argument).
    """


class NoCrossoverError(NotApplicableError):
    """The plant's phase never reaches -180 degrees: it has no ultimate point.

    Code that treats such a plant differently catches this, not the general
    :class:`InvalidParameterError` (which would also hide a wrong argument).
    """


class InvalidDataError(RelayTuneError, ValueError):
    """Measured data are unusable: missing columns, NaN, unsorted time, clipping, ..."""


class LimitCycleNotFoundError(RelayTuneError, RuntimeError):
    """No sustained relay oscillation (or too few settled cycles) in the data."""


class IdentificationError(RelayTuneError, RuntimeError):
    """A model cannot be identified from the measured limit cycle."""


class SimulationError(RelayTuneError, RuntimeError):
    """A simulation diverged or cannot be carried out with the given settings."""


class NotFittedError(RelayTuneError, ValueError, AttributeError):
    """An estimator was used before ``fit``."""


class ModelFileError(RelayTuneError, ValueError):
    """A persisted model file is truncated, tampered with or of another schema."""


class HardwareError(RelayTuneError, OSError):
    """A rig, serial port or instrument failed."""


class ExternalToolError(RelayTuneError, RuntimeError):
    """An external program (such as ngspice) is missing or failed."""


class RelayTuneWarning(UserWarning):
    """Base class of relaytune warnings."""


class NoisySignalWarning(RelayTuneWarning):
    """The trace is noisy enough to degrade the measurement, but still usable."""


class DataWarning(RelayTuneWarning):
    """The data needed repair (resampling, dropped transient, ...)."""


class OutOfDomainWarning(RelayTuneWarning):
    """A query lies outside the domain a learned model was trained on."""
