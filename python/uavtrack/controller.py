"""The step-by-step controller in Python, with typed results (as ``measure()`` returns).

:class:`Controller` wraps the compiled core's controller: ``outer_step`` (metrology, velocity
estimate and position loop for one camera frame), ``position_step`` (the position loop on a
given error state) and ``attitude_step`` (the attitude loop). Each returns a frozen result
object with the documented attributes; ``result["thrust"]`` also works, for code written
against the earlier dict results. Pixels are real-image pixels, origin at the image's top-left
corner, u along body X, n along body Y (principal point (u0, n0), (80, 60) for the paper's
camera). For the gates and the target-loss behaviour use :class:`uavtrack.SupervisedController`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavtrack import _args, _core


class _ByKey:
    """``result["name"]`` for ``result.name`` (the earlier dict interface)."""

    def __getitem__(self, key: str) -> Any:
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)

    def keys(self) -> list[str]:
        return [f.name for f in dataclasses.fields(self)]  # type: ignore[arg-type]


@dataclass(frozen=True)
class PositionStep(_ByKey):
    """What the position loop commands (eqs. 20-23, 43)."""

    thrust: float
    """u1 (N)."""
    attitude_cmd: np.ndarray
    """(3,) commanded (phi_d, theta_d, psi_d) (rad)."""
    force: np.ndarray
    """(3,) the force F of eq. (20) before limits, NED (N)."""
    s: np.ndarray
    """(3,) s of eq. (23)."""
    inside_boundary: bool
    """|s| < epsilon."""
    limited: bool
    """A thrust or tilt limit acted."""


@dataclass(frozen=True)
class OuterStep(PositionStep):
    """One camera frame through the outer loop: the command and the estimates it used."""

    delta_xi: np.ndarray
    """(3,) estimated error state, UAV minus desired point, NED (m)."""
    delta_v: np.ndarray
    """(3,) estimated velocity error, UAV minus target, NED (m/s)."""
    desired_height_m: float
    """z_d of the observation circle (m)."""


@dataclass(frozen=True)
class AttitudeStep(_ByKey):
    """What the attitude loop commands (eqs. 44-45)."""

    torque: np.ndarray
    """(3,) body torque tau, FRD (N m)."""
    s: np.ndarray
    """(3,) s' of eq. (45)."""
    inside_boundary: bool
    """|s'| < epsilon'."""


def _typed(cls: type, d: dict[str, Any]) -> Any:
    return cls(**{f.name: d[f.name] for f in dataclasses.fields(cls)})


class Controller:
    """The outer and attitude loops of a scenario config (``Scenario.to_config()``)."""

    def __init__(self, config: dict[str, Any]) -> None:
        self._core = _core.Controller(config)
        self._outer = _args.friendly(self._core.outer_step)
        self._position = _args.friendly(self._core.position_step)
        self._attitude = _args.friendly(self._core.attitude_step)

    def outer_step(
        self, features_px: Any, flow_px: Any, rpy: Any, body_rates: Any, height: float
    ) -> OuterStep:
        """Metrology, velocity estimation and the position loop for one camera frame:
        ``features_px`` and ``flow_px`` (N, 2) real-image pixels and px/s, ``rpy`` (rad),
        ``body_rates`` (rad/s), altimeter ``height`` (m). A failure status raises
        :class:`uavtrack.StatusError`."""
        return _typed(OuterStep, self._outer(features_px, flow_px, rpy, body_rates, height))

    def position_step(self, delta_xi: Any, delta_v: Any) -> PositionStep:
        """The position loop (20)-(23), (43) on a given error state (NED, m and m/s)."""
        return _typed(PositionStep, self._position(delta_xi, delta_v))

    def attitude_step(self, rpy: Any, body_rates: Any, rpy_cmd: Any) -> AttitudeStep:
        """The attitude loop (44)-(45) tracking ``rpy_cmd`` (rad)."""
        return _typed(AttitudeStep, self._attitude(rpy, body_rates, rpy_cmd))
