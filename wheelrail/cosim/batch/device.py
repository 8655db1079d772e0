"""Where a batch's arrays live: numpy on the CPU (the default), or CuPy on a GPU."""
from __future__ import annotations

from typing import Any

import numpy as np

from vehicle_model.batch import to_host  # noqa: F401 -- the one definition, in the physics' batch module

from ...errors import ScenarioError

#: The devices a batch runs on.
DEVICES = ("cpu", "gpu")


def array_module(device: str = "cpu") -> Any:
    """numpy for "cpu"; cupy for "gpu" (ScenarioError naming --device when CuPy or a GPU is
    missing).  The numpy path never imports CuPy."""
    if device == "cpu":
        return np
    if device != "gpu":
        raise ScenarioError(f'--device must be "cpu" or "gpu", got {device!r}', key="device")
    try:
        import cupy  # noqa: PLC0415 -- optional, only for --device gpu
    except ImportError:
        raise ScenarioError("--device gpu needs CuPy (e.g. pip install cupy-cuda12x), which is not installed",
                            key="device") from None
    try:
        if cupy.cuda.runtime.getDeviceCount() < 1:
            raise RuntimeError("no CUDA device")
    except Exception as exc:  # noqa: BLE001 -- CuPy without a usable GPU
        raise ScenarioError(f"--device gpu: CuPy finds no usable GPU ({exc})", key="device") from None
    return cupy


def gpu_available() -> bool:
    """Whether ``--device gpu`` would run here."""
    try:
        array_module("gpu")
    except ScenarioError:
        return False
    return True
