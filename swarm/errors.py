"""Errors that mean "the input is wrong" (the CLI exits with code 2 on these), and how a
message shows the value it refuses (`shown`)."""

from .fields.waveforms import FieldError, UnsafeFieldError
from .limits import TooLargeError
from .population import DesignError


class ScenarioError(ValueError):
    """An invalid scenario file; the message starts with the key path, e.g. `swimmers[1].c1`."""


class DeviceError(ValueError):
    """A device that is not available here or not understood."""


class ClusterError(ValueError):
    """A Dask scheduler that cannot be reached, has no workers, or whose workers cannot run swarm."""


class OutputError(ValueError):
    """An output path that cannot be written; the message starts with the path."""


class OptionError(ValueError):
    """A command-line option out of its range or at odds with another; the message names it."""


InputError = (ScenarioError, DesignError, FieldError, UnsafeFieldError, DeviceError, ClusterError, OutputError,
              OptionError, TooLargeError)


def plain(v):
    """v with numpy scalars and arrays as Python numbers and lists (for messages and TOML)."""
    if hasattr(v, "tolist") and type(v).__module__ == "numpy":
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return type(v)(plain(x) for x in v)
    return v


def digits(n: int) -> int:
    """The number of decimal digits of |n|, without converting it to text (Python refuses to
    write a whole number of more than 4300 digits)."""
    import math

    n = abs(n)
    d = max(1, int(n.bit_length() * math.log10(2)))
    return d + (n >= 10**d)


def shown(v, limit: int = 80) -> str:
    """repr(v), shortened for a message: a 100,000-character value is not echoed back; a
    number beyond float range is shown by its size, numpy scalars as plain numbers."""
    v = plain(v)
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10**30:
        return f"a whole number of {digits(v)} digits"
    r = repr(v)
    if len(r) <= limit:
        return r
    size = f"{len(v)} characters" if isinstance(v, str) else f"{len(r)} characters written"
    return f"{r[:limit - 20]}... ({size})"
