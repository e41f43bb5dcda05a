"""The project's exception tree.

Every error sea_multilink raises on bad input derives from :class:`SeaError` and from the
builtin that matches it, so ``except ValueError`` keeps working for callers that do not know
this package. Messages name the file, the key, the value and what is allowed.
"""

from __future__ import annotations

from pathlib import Path


class SeaError(Exception):
    """Base class of every sea_multilink error."""


class ConfigError(SeaError, ValueError):
    """A robot configuration (YAML) or the URDF it points to is invalid.

    Args:
        message: what is wrong and what is allowed.
        file: the file in which the problem is (YAML or URDF), if known.
        key: the dotted key inside that file (e.g. ``joints[0].stiffness``), if any.
    """

    def __init__(self, message: str, file: str | Path | None = None, key: str | None = None):
        self.file = str(file) if file is not None else None
        self.key = key
        self.reason = message
        where = []
        if self.file:
            where.append(self.file)
        if key:
            where.append(f"key '{key}'")
        prefix = ": ".join([", ".join(where)]) + ": " if where else ""
        super().__init__(prefix + message)


class ModelError(ConfigError):
    """The URDF loads but describes a physically invalid model (zero mass, inertia not PD, ...)."""


class LogFormatError(SeaError, ValueError):
    """A log file does not follow the log format (docs/log-format.md).

    Args:
        message: what is wrong and what is allowed.
        file: the log file.
        row: 1-based line number in the CSV file (the header is line 1), if the problem has one.
        column: the column name, if the problem has one.
    """

    def __init__(
        self,
        message: str,
        file: str | Path | None = None,
        row: int | None = None,
        column: str | None = None,
    ):
        self.file = str(file) if file is not None else None
        self.row = row
        self.column = column
        self.reason = message
        where = [self.file] if self.file else []
        if row is not None:
            where.append(f"line {row}")
        if column is not None:
            where.append(f"column '{column}'")
        prefix = ", ".join(where) + ": " if where else ""
        super().__init__(prefix + message)


class InputError(SeaError, ValueError):
    """An argument passed to the Python API has the wrong shape or a non-finite value."""


class SimulationError(SeaError, RuntimeError):
    """The simulation diverged (non-finite state) or a controller returned an invalid command."""


class IdentificationError(SeaError, ValueError):
    """Identification or calibration data cannot determine what was asked: too little
    excitation (the message names the regressor's condition number and the undetermined
    parameters or combinations), too few valid samples, or inconsistent inputs."""


class RigConnectionError(SeaError, ConnectionError):
    """A rig's device does not answer (no measurement after start): the message names the
    address and what to check."""


class MappingError(ConfigError):
    """An import mapping file (docs/import.md) is invalid, or does not fit the robot or the
    recording it is used with. ``file`` is the mapping file, ``key`` the dotted key in it."""


class RecordingError(SeaError, ValueError):
    """A ROS 2 bag or MCAP file cannot be read, or does not hold what the mapping says (a
    missing topic, a message without the field, too few samples)."""


class OutputError(SeaError, ValueError):
    """An output path cannot be used: it is one of the inputs, a directory, or not writable.
    Raised before any computation, so that nothing is lost."""


class MissingDependencyError(SeaError, ImportError):
    """An optional dependency is not installed; the message names the pip command."""
