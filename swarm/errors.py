"""Errors that mean "the input is wrong" (the CLI exits with code 2 on these)."""

from .fields.waveforms import FieldError, UnsafeFieldError
from .limits import TooLargeError
from .outputs.io import OutputError
from .population import DesignError


class ScenarioError(ValueError):
    """An invalid scenario file; the message starts with the key path, e.g. `swimmers[1].c1`."""


class DeviceError(ValueError):
    """A device that is not available here or not understood."""


class ClusterError(ValueError):
    """A Dask scheduler that cannot be reached, has no workers, or whose workers cannot run swarm."""


InputError = (ScenarioError, DesignError, FieldError, UnsafeFieldError, DeviceError, ClusterError, OutputError,
              TooLargeError)
