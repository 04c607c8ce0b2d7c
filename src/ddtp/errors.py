"""Exception hierarchy: every user-facing failure is one of these, so a stage can print one line.

Each error names the offending key or file and what was expected; :mod:`ddtp.cli` turns it into
a single ``error: ...`` line on stderr and a non-zero exit code.
"""

from __future__ import annotations


class DdtpError(Exception):
    """Base class of all errors a user can cause (bad config, bad data, bad input)."""

    exit_code = 2


class ConfigError(DdtpError):
    """A configuration value is unknown, of the wrong type or outside its valid range."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        super().__init__(f"config key '{key}': {message}")


class ArgumentError(DdtpError):
    """A library function's argument is outside what it accepts.  It names the argument, not a config
    key: the library does not know where a value came from.  The stage that passed a config value maps
    it to its key (:func:`ddtp.cli.config_keys`)."""

    def __init__(self, argument: str, message: str) -> None:
        self.argument, self.message = argument, message
        super().__init__(f"argument '{argument}': {message}")


class PlanningError(DdtpError):
    """A planner found no admissible next step (every candidate leaves the feasible set)."""


class DataError(DdtpError):
    """A data file is missing, empty, truncated or holds invalid values."""

    def __init__(self, path: object, message: str) -> None:
        self.path = str(path)
        super().__init__(f"file '{self.path}': {message}")


class ModelFileError(DataError):
    """A model file is missing or does not match what the caller expects."""


class PlantLimitError(DdtpError):
    """An input trajectory was refused by the stage twin's guard (workspace, absolute limits)."""


class CalibrationMiss(DdtpError):
    """The stage twin misses a calibration target (:mod:`ddtp.plant.calibration`): no later table should
    be built on it."""

    def __init__(self, stage: str, missed: list) -> None:
        self.missed = list(missed)
        super().__init__(
            f"{stage}: the twin misses {len(self.missed)} calibration target(s): "
            + "; ".join(f"{c.name}: {c.measured} (target {c.target})" for c in self.missed)
        )


class GeometryError(DdtpError):
    """A contour is degenerate, not finite, or does not fit where it is placed."""
