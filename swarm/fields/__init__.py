"""Driving fields h(t) shared by every swimmer (SPEC section 2).

    Cosine(hmin, hmax, dbdt=None, omega=None, phi0=0.0, *, frequency=None, units=None)
    Triangle(hi, lo, dbdt=None, phi0=0.0, clip=1.0, *, period=None, frequency=None, units=None)
    Schedule(turning_points, dbdt, clip=1.0)  /  Schedule.from_segments([(hi, lo, periods), ...], dbdt)
    Samples(t, h)
    Triangle.sweep(hi=np.linspace(0.8, 1.02, 5), lo=0.5, dbdt=0.59)   -> FieldSweep, one field each

Every field is encoded once as a PieceTable (swarm.fields.table) that the host and the
Warp kernels evaluate alike; it knows the field's period, its kinks and its safety.
Every kind is registered in swarm.fields.registry with its parameters and uses; scenario
files, design libraries and optimization spaces read them from there (docs/pages/reference/fields.md).
"""

from . import registry
from .registry import LIBRARY, SCENARIO, SPACE, Param, register, unregister
from .table import H_LIMIT, SLEW_LIMIT, PieceTable
from .sweep import FieldSweep
from .waveforms import ConstantFieldWarning, Cosine, Field, FieldError, Samples, Schedule, Triangle, UnsafeFieldError

__all__ = ["ConstantFieldWarning", "Cosine", "Field", "FieldError", "FieldSweep", "H_LIMIT", "LIBRARY", "Param", "PieceTable",
           "SCENARIO", "SLEW_LIMIT", "SPACE", "Samples", "Schedule", "Triangle", "UnsafeFieldError", "register",
           "registry", "unregister"]
