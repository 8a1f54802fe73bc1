"""Named exceptions of lwa4_posture_control; each message says what to change."""


class Lwa4Error(Exception):
    """Base class of every error this package raises on purpose."""


class ResourceNotFound(Lwa4Error, FileNotFoundError):
    """A packaged data file (URDF, config, launch file) was found in none of its places."""


class InvalidInput(Lwa4Error, ValueError):
    """A state, command, direction, gain or parameter is malformed (size, finiteness, range)."""


class UnknownObjective(InvalidInput):
    """An objective name that is not registered in ``core.control.objectives.OBJECTIVES``."""


class ModelError(Lwa4Error):
    """The robot description cannot be used: missing file, parse error, unsupported joint,
    missing frame or joint."""


class BagError(Lwa4Error):
    """A bag cannot be written (output exists) or read (not a bag, no readable data)."""


class OutputPathError(Lwa4Error):
    """An output path cannot be used: it is an existing file, lies inside a file, or is not
    writable. The message is one line naming the option and the path."""


class SweepError(Lwa4Error):
    """A sweep cannot run: its output directory holds a different spec, or the Dask
    scheduler cannot be reached. The message is one line."""
