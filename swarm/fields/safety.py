"""The in-vivo safety limits of a field (SPEC section 2) and the one message that says a
field breaks them: who (a field, a key path, a waveform), where, and how to run it anyway."""

from __future__ import annotations

from .table import H_LIMIT, SLEW_LIMIT

LIMITS = f"|h| <= {H_LIMIT:g}, |dh/dt| <= {SLEW_LIMIT:g}"
SHOWN = 3  # violations named in a message (a long schedule can break the limits in every ramp)


def unsafe_message(who: str, violations: list[str], remedy: str = "") -> str:
    """'<who>: exceeds the in-vivo safety limits (|h| <= 1, |dh/dt| <= 0.59): <where>. <remedy>'."""
    shown = violations[:SHOWN] + ([f"and {len(violations) - SHOWN} more"] if len(violations) > SHOWN else [])
    text = f"{who}: exceeds the in-vivo safety limits ({LIMITS}): " + "; ".join(shown)
    return text + (f". {remedy}" if remedy else "")
