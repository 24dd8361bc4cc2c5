"""Steady-state statistics as in the paper's Table 2, and other run metrics.

Table 2 reports, per axis, the mean, the amplitude ``(max - min) / 2`` and the accuracy
``|mean| + 3 std`` ("3 sigma") of the steady-state position error. The paper does not say
which window it uses; here the window is the second half of the run (``t >= T/2``; for the
60 s hover presets, 30-60 s). The PD loop's horizontal transient is slow: with a window from
10 s its residual transient inflates the amplitude by about 30 %. Axes x and y are the true
horizontal error (UAV minus target centroid), z is the true height error e_h = h - z_d.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavtrack.simulation import SimulationResult

SETTLING_THRESHOLD_M = 0.05
"""Horizontal error below which a run counts as settled (the paper's 0.05 m)."""

SETTLING_RIPPLE_MARGIN = 1.2
"""When the steady-state ripple reaches the settling band, :func:`settling` widens the band to
this multiple of the ripple (the error's envelope plus 20 %)."""

NOISE_FIELDS = ("pixel_std_px", "flow_std_px_s", "gyro_std_rad_s", "attitude_std_rad", "altimeter_std_m")
"""The sensor-noise standard deviations of a Scenario."""


class RunNotOkError(RuntimeError):
    """A run that a figure or a table needs did not end ``ok`` (exit code 1 on the command line)."""


AXES = ("x", "y", "z")


@dataclass(frozen=True)
class AxisStats:
    """Steady-state statistics of one error component (m)."""

    mean: float
    amplitude: float
    accuracy: float
    std: float

    def to_dict(self) -> dict[str, float]:
        return {"mean": self.mean, "amplitude": self.amplitude, "accuracy": self.accuracy}


def default_window_start(result: SimulationResult) -> float:
    """Start of the default steady-state window: half the scenario's duration (s)."""
    return 0.5 * result.scenario.duration_s


def window_mask(result: SimulationResult, start_s: float | None = None) -> np.ndarray:
    """Boolean mask of the samples with ``t >= start_s`` (default: the second half of the run)."""
    if start_s is None:
        start_s = default_window_start(result)
    if not np.isfinite(start_s) or start_s < 0:
        raise ValueError(f"start_s must be finite and >= 0, got {start_s}")
    mask = result.t >= start_s
    if not mask.any():
        raise ValueError(
            f"the run ends at t = {result.duration:g} s, before the steady-state window starts "
            f"(start_s = {start_s:g} s); run longer or pass a smaller start_s"
        )
    return mask


def position_errors(result: SimulationResult) -> np.ndarray:
    """(T, 3) true errors: horizontal x, y (UAV minus target centroid) and e_h (m)."""
    return np.column_stack([result.rel_position_true[:, :2], result.height_error])


def axis_stats(values: np.ndarray) -> AxisStats:
    """Table 2 statistics of a 1-D error series."""
    mean = float(np.mean(values))
    std = float(np.std(values))
    return AxisStats(
        mean=mean,
        amplitude=float((np.max(values) - np.min(values)) / 2),
        accuracy=abs(mean) + 3 * std,
        std=std,
    )


def steady_state(result: SimulationResult, start_s: float | None = None) -> dict[str, AxisStats]:
    """Table 2 statistics per axis over ``t >= start_s`` (default: the second half of the run):
    {"x", "y", "z"} -> AxisStats."""
    errors = position_errors(result)[window_mask(result, start_s)]
    return {axis: axis_stats(errors[:, i]) for i, axis in enumerate(AXES)}


def settling_time(result: SimulationResult, threshold_m: float = SETTLING_THRESHOLD_M) -> float | None:
    """First time after which the horizontal error stays below ``threshold_m`` (s), or None."""
    horizontal = np.linalg.norm(result.rel_position_true[:, :2], axis=1)
    outside = np.flatnonzero(horizontal >= threshold_m)
    if len(outside) == 0:
        return float(result.t[0])
    last = outside[-1]
    if last + 1 >= len(result.t):
        return None
    return float(result.t[last + 1])


@dataclass(frozen=True)
class Settling:
    """When the horizontal error settled, and into which band.

    Attributes:
        time_s: first time after which |horizontal error| stays below ``band_m`` (s); None if
            it is still outside at the end of the run.
        band_m: the band used (m): ``threshold_m``, or ``SETTLING_RIPPLE_MARGIN x ripple_m``
            when the ripple reaches the threshold (``relative``).
        ripple_m: largest |horizontal error| in the steady-state window (m; NaN if the run
            ends before the window starts).
        threshold_m: the band asked for (m).
        relative: whether the band was widened because the ripple reaches ``threshold_m``.
    """

    time_s: float | None
    band_m: float
    ripple_m: float
    threshold_m: float
    relative: bool

    def describe(self) -> str:
        """One plain sentence, as ``uavtrack run`` prints it."""
        if not self.relative:
            when = (
                "never (still outside at the end of the run)"
                if self.time_s is None
                else f"{self.time_s:.2f} s"
            )
            return f"settling time (|horizontal error| < {self.band_m:g} m): {when}"
        when = "never" if self.time_s is None else f"{self.time_s:.2f} s"
        return (
            f"settling time: {when}, into |horizontal error| < {self.band_m:.3f} m "
            f"({SETTLING_RIPPLE_MARGIN:g} x the steady-state ripple of {self.ripple_m:.3f} m; "
            f"the ripple exceeds {self.threshold_m:g} m, so the error never stays below that)"
        )

    def to_dict(self) -> dict[str, object]:
        return {
            "time_s": self.time_s,
            "band_m": self.band_m,
            "ripple_m": self.ripple_m,
            "threshold_m": self.threshold_m,
            "relative": self.relative,
        }


def settling(
    result: SimulationResult, threshold_m: float = SETTLING_THRESHOLD_M, start_s: float | None = None
) -> Settling:
    """Settling time that means something under a disturbance ripple.

    The ripple is the largest |horizontal error| in the steady-state window (``t >= start_s``;
    default: the second half of the run). While it stays below ``threshold_m``, this is
    :func:`settling_time` with that band. When the ripple reaches it, no run ever settles
    inside the band (the old answer "never"); the band becomes ``SETTLING_RIPPLE_MARGIN``
    times the ripple, and the time says when the transient ended and only the ripple was left.
    """
    if not (np.isfinite(threshold_m) and threshold_m > 0):
        raise ValueError(f"threshold_m must be finite and > 0, got {threshold_m}")
    horizontal = np.linalg.norm(result.rel_position_true[:, :2], axis=1)
    try:
        window = horizontal[window_mask(result, start_s)]
    except ValueError:  # the run ends before the window starts
        window = np.empty(0)
    window = window[np.isfinite(window)]
    ripple = float(np.max(window)) if len(window) else float("nan")
    relative = bool(np.isfinite(ripple) and ripple >= threshold_m)
    band = SETTLING_RIPPLE_MARGIN * ripple if relative else threshold_m
    return Settling(
        time_s=settling_time(result, band),
        band_m=band,
        ripple_m=ripple,
        threshold_m=threshold_m,
        relative=relative,
    )


def noise_free(scenario: object) -> bool:
    """Whether every sensor-noise standard deviation of ``scenario`` is zero (the hover
    presets): its velocity estimate is then exact up to rounding."""
    return all(getattr(scenario, name) == 0 for name in NOISE_FIELDS)


def centroid_max_px(result: SimulationResult, start_s: float | None = None) -> float:
    """Largest distance of the virtual centroid from the image centre in the window, over the
    samples where the target is tracked (px; NaN if it never is)."""
    distance = np.linalg.norm(result.centroid_px[window_mask(result, start_s)], axis=1)
    distance = distance[np.isfinite(distance)]  # NaN where the target is not tracked
    return float(np.max(distance)) if len(distance) else float("nan")


def velocity_estimate_rms(result: SimulationResult, start_s: float | None = None) -> float:
    """RMS of |dv_est - dv_true| in the window, over the tracked samples (m/s; NaN if none)."""
    err = (result.rel_velocity_est - result.rel_velocity_true)[window_mask(result, start_s)]
    sq = np.sum(err**2, axis=1)
    sq = sq[np.isfinite(sq)]  # estimates are NaN where the target is not tracked
    return float(np.sqrt(np.mean(sq))) if len(sq) else float("nan")


def tracking_rms(result: SimulationResult, start_s: float | None = None) -> float:
    """RMS of the 3-D true position error (x, y, e_h) in the window (m)."""
    err = position_errors(result)[window_mask(result, start_s)]
    return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))


def drift_while_lost(result: SimulationResult) -> float:
    """The largest horizontal distance (m) the vehicle moved from where it was when the target
    was lost, over every interval in which the supervisor was not tracking after having tracked
    (hold and search; 0 when the target was never lost)."""
    mode = result.tracking_mode
    tracked = np.flatnonzero(mode == 0)
    if not len(tracked):
        return 0.0
    worst = 0.0
    lost = (mode != 0) & (np.arange(len(mode)) > tracked[0])
    edges = np.flatnonzero(np.diff(np.concatenate(([0], lost.astype(np.int8), [0]))))
    for start, stop in zip(edges[::2], edges[1::2]):
        anchor = result.position[start - 1, :2]
        moved = np.hypot(*(result.position[start:stop, :2] - anchor).T)
        worst = max(worst, float(moved.max()))
    return worst


def summary(result: SimulationResult, start_s: float | None = None) -> dict[str, object]:
    """The metrics of ``uavtrack run --json``."""
    scenario = result.scenario
    out: dict[str, object] = {
        "scenario": scenario.name,
        "controller": scenario.controller,
        "status": result.status,
        "message": result.message,
        "desired_height_m": result.desired_height,
        "duration_s": result.duration,
    }
    try:
        stats = steady_state(result, start_s)
    except ValueError:
        stats = None
    out["steady_state"] = {a: s.to_dict() for a, s in stats.items()} if stats else None
    start = default_window_start(result) if start_s is None else start_s
    out["steady_state_window_s"] = [start, result.duration]
    out["settling_time_s"] = settling_time(result)
    out["settling"] = settling(result, start_s=start_s).to_dict()
    out["noise_free"] = noise_free(scenario)
    out["centroid_max_px"] = centroid_max_px(result, start_s) if stats else None
    out["velocity_estimate_rms_mps"] = velocity_estimate_rms(result, start_s) if stats else None
    out["tracking_rms_m"] = tracking_rms(result, start_s) if stats else None
    out["events"] = [{"t": round(float(e["t"]), 6), "kind": e["kind"]} for e in result.events]
    out["nan_in_commands"] = result.nan_in_commands
    out["time_tracking_fraction"] = float(np.mean(result.tracking_mode == 0)) if len(result.t) else 0.0
    out["features_rejected_total"] = int(np.sum(result.features_rejected))
    out["drift_while_lost_m"] = drift_while_lost(result)
    return out
