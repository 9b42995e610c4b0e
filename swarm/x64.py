"""jax's scoped switch of 64-bit types, under its name in every supported jax release
(`jax.enable_x64` in newer releases, `jax.experimental.enable_x64` in older ones): the one
place that knows where it lives."""

from __future__ import annotations


def enable_x64(on: bool = True):
    """A context manager in which jax uses float64 (on) or float32 (off) types, whatever the
    process-wide jax_enable_x64 setting."""
    import jax

    scoped = getattr(jax, "enable_x64", None)
    if scoped is None:
        from jax.experimental import enable_x64 as scoped
    return scoped(on)
