"""MAVLink for uavtrack: a companion-computer program that flies the vision controller on PX4 or
ArduPilot, and a loopback rig (a vehicle double made of uavtrack's own plant) to test it.

Needs ``pymavlink`` (the extra ``uavtrack[mavlink]``). This package itself imports without it,
so that the command line can say what is missing; its contents raise ImportError naming the
extra::

    from uavtrack.mavlink import Companion, CompanionConfig, run_loopback

See docs/flight.md for the wiring, the rates, the failsafes and the measured latency.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Companion": "uavtrack.mavlink.companion",
    "CompanionConfig": "uavtrack.mavlink.companion",
    "CompanionEvent": "uavtrack.mavlink.companion",
    "CompanionReport": "uavtrack.mavlink.companion",
    "LoopbackCamera": "uavtrack.mavlink.vehicle",
    "VehicleDoubleLink": "uavtrack.mavlink.vehicle",
    "VehicleReport": "uavtrack.mavlink.vehicle",
    "LoopbackResult": "uavtrack.mavlink.loopback",
    "run_loopback": "uavtrack.mavlink.loopback",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'uavtrack.mavlink' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
