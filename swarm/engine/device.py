"""Where a batch runs: the device policy (the `device` setting, else the environment variable
SWARM_DEVICE, else the CPU) and the CPU threads this process may use."""

from __future__ import annotations

import os

import warp as wp

from ..errors import DeviceError, shown
from .startup import init

DEVICE_VARIABLE = "SWARM_DEVICE"  # environment: the default device


def resolve_device(device: str | None = None) -> str:
    """'cpu' (default), 'cuda' / 'cuda:N' (error if absent) or 'auto' (CUDA when present).
    The environment variable SWARM_DEVICE sets the default."""
    init()
    where = "device"
    if not device and os.environ.get(DEVICE_VARIABLE):
        device, where = os.environ[DEVICE_VARIABLE], DEVICE_VARIABLE  # the messages name where it came from
    device = device or "cpu"
    if device == "auto":
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if device.startswith("cuda"):
        if not wp.is_cuda_available():
            raise DeviceError(f"{where} {shown(device)}: no CUDA device is available here (use 'cpu' or 'auto')")
        if device != "cuda" and device not in {d.alias for d in wp.get_cuda_devices()}:
            raise DeviceError(f"{where} {shown(device)}: no such CUDA device (have: "
                              + ", ".join(d.alias for d in wp.get_cuda_devices()) + ")")
        return "cuda:0" if device == "cuda" else device
    if device != "cpu":
        raise DeviceError(f"{where}: must be 'cpu', 'cuda', 'cuda:N' or 'auto', got {shown(device)}")
    return device


def default_threads() -> int:
    """The CPU cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
