"""Driving fields h(t) shared by every swimmer (SPEC section 2).

    Cosine(hmin, hmax, dbdt=None, omega=None, phi0=0.0)
    Triangle(hi, lo, dbdt, phi0=0.0, clip=1.0)
    Schedule(turning_points, dbdt, clip=1.0)  /  Schedule.from_segments([(hi, lo, periods), ...], dbdt)
    Samples(t, h)

Every field is encoded once as a PieceTable (swarm.fields.table) that the host and the
Warp kernels evaluate alike; it knows the field's period, its kinks and its safety.
Every kind is registered in swarm.fields.registry with its parameters and uses; scenario
files, design libraries and optimization spaces read them from there (docs/pages/reference/fields.md).
"""

from . import registry
from .registry import LIBRARY, SCENARIO, SPACE, Param, register, unregister
from .table import H_LIMIT, SLEW_LIMIT, PieceTable
from .waveforms import ConstantFieldWarning, Cosine, Field, FieldError, Samples, Schedule, Triangle, UnsafeFieldError

__all__ = ["ConstantFieldWarning", "Cosine", "Field", "FieldError", "H_LIMIT", "LIBRARY", "Param", "PieceTable",
           "SCENARIO", "SLEW_LIMIT", "SPACE", "Samples", "Schedule", "Triangle", "UnsafeFieldError", "register",
           "registry", "unregister"]
