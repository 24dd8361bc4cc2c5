"""Running a scenario in the compiled core, and the result it returns."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavtrack import _core, export
from uavtrack.scenario import Scenario

TRACKING_MODES = ("tracking", "hold", "search")
"""Names of the supervisor modes, indexed by SimulationResult.tracking_mode."""

ARRAY_FIELDS: tuple[str, ...] = (
    "t",
    "position",
    "velocity",
    "attitude",
    "body_rates",
    "target_position",
    "target_velocity",
    "features_px",
    "virtual_features_px",
    "centroid_px",
    "radius_px",
    "rel_position_est",
    "rel_position_true",
    "rel_velocity_est",
    "rel_velocity_true",
    "height_error",
    "thrust",
    "torque",
    "attitude_cmd",
    "rotor_speeds",
    "switching_outer",
    "switching_inner",
    "tracking_mode",
    "features_rejected",
    "height_rejected",
    "frame_dropped",
)
"""Names of the time-series fields of :class:`SimulationResult` (first axis time)."""


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A recorded closed-loop run. NED frame, SI units; T samples, N target features.

    Attributes:
        t: (T,) time (s).
        position, velocity: (T, 3) true UAV position (m) and velocity (m/s), NED.
        attitude: (T, 3) true (roll, pitch, yaw) (rad).
        body_rates: (T, 3) true body rates (rad/s).
        target_position, target_velocity: (T, 3) centroid of the target points (m) and its
            velocity (m/s).
        features_px: (T, N, 2) measured real-image features (px), NaN where not visible.
        virtual_features_px: (T, N, 2) centred virtual-image features (px), NaN where not visible.
        centroid_px: (T, 2) virtual centroid, eq. (8) (px; (0, 0) is the image centre).
        radius_px: (T,) observation-circle radius, eq. (10) (px).
        rel_position_est, rel_position_true: (T, 3) the error state dxi, UAV minus desired point
            (target centroid at the desired height), estimated by the metrology and true (m).
        rel_velocity_est, rel_velocity_true: (T, 3) dv, UAV minus target velocity (m/s).
        height_error: (T,) true e_h = h - z_d (m), positive when too high.
        thrust: (T,) commanded u1 (N).  torque: (T, 3) commanded tau (N m).
        attitude_cmd: (T, 3) (phi_d, theta_d, psi_d) (rad).
        rotor_speeds: (T, 4) rotor speeds (rad/s); zeros with the ideal actuator.
        switching_outer, switching_inner: (T,) bool, |s| < eps in the position / attitude loop.
        tracking_mode: (T,) uint8 supervisor mode: 0 tracking, 1 hold (just lost), 2 search
            (level and climb); see TRACKING_MODES. Estimates are NaN where the mode is not 0.
        features_rejected: (T,) uint8 feature rows dropped by the gates in the last frame.
        height_rejected, frame_dropped: (T,) bool, the last altimeter reading was rejected /
            the last camera frame was lost.
        events: list of {"t": s, "kind": "target_lost" | "target_reacquired" | "target_acquired"}.
        desired_height: true z_d from the target geometry (m).
        status: "ok" or why the run stopped early ("target_not_visible", "diverged", ...).
        message: a human-readable status with the time it happened.
        scenario: the scenario that produced it.
    Measured quantities are held between camera frames (sample-and-hold at the camera rate).
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    attitude: np.ndarray
    body_rates: np.ndarray
    target_position: np.ndarray
    target_velocity: np.ndarray
    features_px: np.ndarray
    virtual_features_px: np.ndarray
    centroid_px: np.ndarray
    radius_px: np.ndarray
    rel_position_est: np.ndarray
    rel_position_true: np.ndarray
    rel_velocity_est: np.ndarray
    rel_velocity_true: np.ndarray
    height_error: np.ndarray
    thrust: np.ndarray
    torque: np.ndarray
    attitude_cmd: np.ndarray
    rotor_speeds: np.ndarray
    switching_outer: np.ndarray
    switching_inner: np.ndarray
    tracking_mode: np.ndarray
    features_rejected: np.ndarray
    height_rejected: np.ndarray
    frame_dropped: np.ndarray
    events: list
    desired_height: float
    status: str
    message: str
    scenario: Scenario

    @property
    def ok(self) -> bool:
        """Whether the run completed its full duration."""
        return self.status == "ok"

    @property
    def nan_in_commands(self) -> bool:
        """Whether any commanded thrust, torque or attitude is not finite (never, by design)."""
        return not all(np.isfinite(a).all() for a in (self.thrust, self.torque, self.attitude_cmd))

    @property
    def duration(self) -> float:
        """Last recorded time (s)."""
        return float(self.t[-1]) if len(self.t) else 0.0

    def __repr__(self) -> str:
        return (
            f"SimulationResult(scenario={self.scenario.name!r}, controller={self.scenario.controller!r}, "
            f"samples={len(self.t)}, status={self.status!r})"
        )

    def save(self, path: str | Path) -> Path:
        """Write to a compressed NPZ file; :func:`uavtrack.load` reads it back exactly."""
        return export.save(self, path)

    def to_csv(self, path: str | Path) -> Path:
        """Write a flat CSV time-series table with a "name [unit]" header."""
        return export.to_csv(self, path)

    def to_dict(self) -> dict[str, Any]:
        """Plain Python types for JSON (NaN and inf become None)."""
        return export.to_dict(self)

    @classmethod
    def _from_core(cls, raw: dict[str, Any], scenario: Scenario) -> SimulationResult:
        for name in ARRAY_FIELDS:
            raw[name].setflags(write=False)
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in raw.items() if k in names}, scenario=scenario)


def simulate_batch(
    scenarios: Sequence[Scenario], threads: int = 0, streams: Sequence[int] | None = None
) -> list[SimulationResult]:
    """Run independent scenarios in parallel on ``threads`` C++ threads (0: every core), with
    the GIL released. Run ``i`` draws its sensor noise from ``(scenario.seed, streams[i])``
    (default ``streams[i] = i``), so the results do not depend on the thread count and any run
    can be replayed alone with :func:`simulate_batch` ``([scenario], streams=[i])``."""
    scenarios = list(scenarios)
    for i, s in enumerate(scenarios):
        if not isinstance(s, Scenario):
            raise TypeError(f"scenarios[{i}] must be a uavtrack.Scenario, got {type(s).__name__}")
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 0:
        raise ValueError(f"threads must be an integer >= 0 (0: all cores), got {threads!r}")
    if streams is not None:
        streams = [int(x) for x in streams]
        if len(streams) != len(scenarios):
            raise ValueError(
                f"streams must have one entry per scenario ({len(scenarios)}), got {len(streams)}"
            )
        if any(x < 0 for x in streams):
            raise ValueError(f"streams must be non-negative integers, got {min(streams)}")
    raws = _core.simulate_batch([s.to_config() for s in scenarios], threads, streams)
    return [SimulationResult._from_core(raw, s) for raw, s in zip(raws, scenarios)]


def simulate(scenario: Scenario) -> SimulationResult:
    """Run ``scenario`` entirely in the compiled core (the GIL is released while it runs)."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a uavtrack.Scenario, got {type(scenario).__name__}")
    raw = _core.simulate(scenario.to_config())
    return SimulationResult._from_core(raw, scenario)


def load(path: str | Path, *, max_bytes: int = export.MAX_LOAD_BYTES) -> SimulationResult:
    """Read a result written by :meth:`SimulationResult.save`. The file is checked before
    any array is read (:func:`uavtrack.export.read`): a malformed or hostile file raises
    ValueError naming the file and what is wrong, and one whose arrays would need more than
    ``max_bytes`` bytes is refused without allocating them."""
    arrays, meta, scenario = export.read(path, ARRAY_FIELDS, max_bytes=max_bytes)
    return SimulationResult(
        **arrays,
        desired_height=float(meta["desired_height"]),
        status=meta["status"],
        message=meta["message"],
        events=[{"t": float(e["t"]), "kind": e["kind"]} for e in meta["events"]],
        scenario=scenario,
    )
