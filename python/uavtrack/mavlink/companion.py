"""The companion computer: vision frames in, MAVLink set-points out (docs/flight.md).

It connects with a pymavlink connection string, exchanges HEARTBEAT with the vehicle, reads
ATTITUDE (attitude and body rates, stamped time_boot_ms), DISTANCE_SENSOR (a downward
rangefinder, cm) and LOCAL_POSITION_NED, takes camera frames from a frame source, pairs each
with the attitude of its exposure time, runs the supervised controller and sends, per frame:

- ``output="attitude"``: SET_ATTITUDE_TARGET (quaternion + normalised thrust, body rates
  ignored: type_mask bits 0-2), for PX4 OFFBOARD or ArduPilot GUIDED_NOGPS; or
- ``output="px4"`` / ``"ardupilot"``: LANDING_TARGET in the frame that autopilot reads.

It never sends a command computed from stale data. It stops commanding, logs the event and
returns when the vehicle's messages stop for ``vehicle_timeout_s``, when the target, once
tracked, stays lost beyond the supervisor's hold time (the supervisor enters search), or when
the vehicle leaves the mode that flies attitude set-points after having entered it. Before the
first sighting it flies the supervisor's search (level and climb on the altimeter) for at most
``acquire_timeout_s``, unless ``search_before_acquisition`` is off. A frame whose exposure the IMU
samples do not cover is dropped (its status is logged), never paired with an older attitude.
Every run is bounded by ``duration_s`` (wall clock) and optionally by frame and message counts.
"""

from __future__ import annotations

import math
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavtrack import flight
from uavtrack.mavlink._link import MAV_COMP_ID_ONBOARD_COMPUTER, connect, mavlink
from uavtrack.scenario import Scenario

OUTPUTS = ("attitude", "px4", "ardupilot")
FRAME_CLOCKS = ("vehicle", "local")

# Why the companion stopped, and whether that is the normal end of a run.
NORMAL_STOPS = ("duration_reached", "frames_ended", "frame_limit", "message_limit")


@dataclass(frozen=True)
class CompanionConfig:
    """How the companion connects, what it sends and when it gives up.

    Attributes:
        connect: pymavlink connection string ("udpin:127.0.0.1:14540", "udpout:HOST:PORT",
            "tcp:HOST:PORT", "/dev/ttyAMA0,921600").
        output: "attitude" (SET_ATTITUDE_TARGET), "px4" or "ardupilot" (LANDING_TARGET).
        hover_throttle: normalised thrust that holds the nominal mass (PX4 MPC_THR_HOVER,
            ArduPilot MOT_THST_HOVER), in (0, 1].
        duration_s: wall-clock bound of a run (s).
        max_frames, max_messages: optional bounds on frames processed and vehicle messages read.
        connect_timeout_s: wait this long for the vehicle's first HEARTBEAT (s).
        vehicle_timeout_s: no message from the vehicle for this long: stop (s).
        imu_wait_s: a frame newer than the last ATTITUDE waits this long for it (s).
        engage_timeout_s: after the first command, the vehicle must enter OFFBOARD / GUIDED_NOGPS
            within this time (s of frame time); "attitude" output only.
        acquire_timeout_s: the target must be seen within this time of the first frame (s of
            frame time).
        search_before_acquisition: until the target is first seen, fly the supervisor's search
            (level, keep yaw, climb at the search rate on the altimeter), as the in-process
            simulation does; False: send nothing until the first sighting.
        frame_clock: "vehicle" (exposure times on the vehicle clock, time_boot_ms) or "local"
            (time.monotonic() of this process, mapped with the ATTITUDE arrival times).
        max_gap_s, max_offset_s, max_latency_s: the frame/IMU pairing (uavtrack.ImuBuffer): a
            lone ATTITUDE sample is used only within max_offset_s of the exposure.
        range_max_age_s: the DISTANCE_SENSOR (and LOCAL_POSITION_NED) reading nearest the
            exposure is used within this time of it (s); else the height is predicted.
        source_system, source_component: this companion's MAVLink ids (191: onboard computer).
        heartbeat_period_s: own HEARTBEAT period (s).
    """

    connect: str = "udpin:127.0.0.1:14540"
    output: str = "attitude"
    hover_throttle: float = 0.5
    duration_s: float = 600.0
    max_frames: int | None = None
    max_messages: int | None = None
    connect_timeout_s: float = 5.0
    vehicle_timeout_s: float = 0.3
    imu_wait_s: float = 0.02
    engage_timeout_s: float = 5.0
    acquire_timeout_s: float = 10.0
    search_before_acquisition: bool = True
    frame_clock: str = "vehicle"
    max_gap_s: float = 0.05
    max_offset_s: float = 0.005
    range_max_age_s: float = 0.05
    max_latency_s: float = 0.5
    source_system: int = 1
    source_component: int = MAV_COMP_ID_ONBOARD_COMPUTER
    heartbeat_period_s: float = 1.0

    def __post_init__(self) -> None:
        if self.output not in OUTPUTS:
            raise ValueError(f"output must be one of {', '.join(map(repr, OUTPUTS))}, got {self.output!r}")
        if self.frame_clock not in FRAME_CLOCKS:
            raise ValueError(f"frame_clock must be 'vehicle' or 'local', got {self.frame_clock!r}")
        if not (math.isfinite(self.hover_throttle) and 0 < self.hover_throttle <= 1):
            raise ValueError(f"hover_throttle must be in (0, 1], got {self.hover_throttle}")
        for names, ok, requirement in _CONFIG_CHECKS:
            for name in names:
                value = getattr(self, name)
                if not ok(value):
                    raise ValueError(f"{name} must be {requirement}, got {value!r}")


def _is_int(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int)


def _finite_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


# CompanionConfig.__post_init__: (fields, check, requirement), in the order they are checked
_CONFIG_CHECKS: tuple[tuple[tuple[str, ...], Callable[[Any], bool], str], ...] = (
    (
        (
            "duration_s",
            "connect_timeout_s",
            "vehicle_timeout_s",
            "engage_timeout_s",
            "acquire_timeout_s",
            "max_gap_s",
            "max_latency_s",
            "heartbeat_period_s",
        ),
        lambda v: _finite_number(v) and v > 0,
        "finite and > 0",
    ),
    (
        ("imu_wait_s", "max_offset_s", "range_max_age_s"),
        lambda v: _finite_number(v) and v >= 0,
        "finite and >= 0",
    ),
    (
        ("max_frames", "max_messages"),
        lambda v: v is None or (_is_int(v) and v >= 1),
        "None or an integer >= 1",
    ),
    (("source_system", "source_component"), lambda v: _is_int(v) and 1 <= v <= 255, "an integer in [1, 255]"),
)


@dataclass(frozen=True)
class CompanionEvent:
    """One entry of the companion's log: wall time since the start (s), the vehicle time of the
    latest ATTITUDE (s, NaN before the first), what happened and a detail."""

    t_wall: float
    t_vehicle: float
    kind: str
    detail: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "t_wall": round(self.t_wall, 6),
            "t_vehicle": None if math.isnan(self.t_vehicle) else round(self.t_vehicle, 6),
            "kind": self.kind,
            "detail": self.detail,
        }


@dataclass
class CompanionReport:
    """What a run did. Times: wall seconds since the start, vehicle seconds (exposure times).

    Attributes:
        stop_reason: why the run ended (NORMAL_STOPS are normal ends; "vehicle_timeout",
            "vision_lost", "mode_left", "not_engaged", "target_not_acquired", "no_heartbeat"
            are failsafes).
        events: the log, in time order.
        frames: frames taken from the source; frames_dropped: {reason: count}.
        command_exposure_s, command_wall_s: per command (or landing-target report) sent, the
            exposure time of its frame and the wall time it was sent.
        step_time_s: per processed frame, wall time from taking the frame to sending (s).
        messages_received: {MAVLink type: count} from the vehicle.
        modes: per processed frame, the supervisor mode; exposure_s: their exposure times.
        estimates: per processed frame, (delta_xi, delta_v) estimated (NaN unless tracking).
    """

    stop_reason: str = ""
    events: list[CompanionEvent] = field(default_factory=list)
    frames: int = 0
    frames_dropped: Counter = field(default_factory=Counter)
    command_exposure_s: list[float] = field(default_factory=list)
    command_wall_s: list[float] = field(default_factory=list)
    step_time_s: list[float] = field(default_factory=list)
    messages_received: Counter = field(default_factory=Counter)
    exposure_s: list[float] = field(default_factory=list)
    modes: list[str] = field(default_factory=list)
    estimates: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    wall_duration_s: float = 0.0
    started_monotonic: float = 0.0
    """time.monotonic() at the start: wall times above are relative to it"""

    @property
    def ok(self) -> bool:
        """The run ended normally (not by a failsafe)."""
        return self.stop_reason in NORMAL_STOPS

    def event_kinds(self) -> list[str]:
        return [e.kind for e in self.events]

    def to_dict(self) -> dict[str, Any]:
        return {
            "stop_reason": self.stop_reason,
            "ok": self.ok,
            "frames": self.frames,
            "frames_dropped": dict(self.frames_dropped),
            "commands_sent": len(self.command_wall_s),
            "messages_received": dict(self.messages_received),
            "wall_duration_s": self.wall_duration_s,
            "events": [e.to_dict() for e in self.events],
        }


class _Vectors:
    """Timestamped vectors (LOCAL_POSITION_NED), the nearest within max_offset_s."""

    def __init__(self, max_offset_s: float, capacity: int = 64) -> None:
        self._items: deque[tuple[float, np.ndarray]] = deque(maxlen=capacity)
        self.max_offset_s = max_offset_s

    def push(self, t: float, v: np.ndarray) -> None:
        if not self._items or t > self._items[-1][0]:
            self._items.append((t, v))

    def at(self, t: float) -> np.ndarray | None:
        if not self._items:
            return None
        t_best, v = min(self._items, key=lambda item: abs(item[0] - t))
        return v if abs(t_best - t) <= self.max_offset_s else None


_END = object()


def _frame_poller(source: Any) -> Callable[[float], Any]:
    """poll(timeout) -> Frame | ImageFrame | None (nothing yet) | _END, for the frame sources the
    companion accepts: an object with poll(timeout), a callable returning a frame or None, or an
    iterable of frames (StopIteration ends the run)."""
    if hasattr(source, "poll"):

        def poll_method(timeout: float) -> Any:
            try:
                return source.poll(timeout)
            except StopIteration:
                return _END

        return poll_method
    if callable(source):

        def poll_callable(timeout: float) -> Any:
            try:
                return source()
            except StopIteration:
                return _END

        return poll_callable
    if isinstance(source, Iterable):
        it: Iterator[Any] = iter(source)

        def poll_iter(timeout: float) -> Any:
            return next(it, _END)

        return poll_iter
    raise TypeError(f"frames must have poll(timeout), be callable or iterable, got {type(source).__name__}")


class Companion:
    """The companion-computer loop (see the module docstring).

    ``Companion(config, scenario)`` takes the controller and supervisor configuration from
    ``scenario`` (its gains, camera, nominal mass, hold time); ``run(frames, front_end=None)``
    flies until a stop condition and returns a :class:`CompanionReport`. ``front_end`` is any
    object with ``process(image, t)`` returning an object with ``features_px`` and ``flow_px``
    (e.g. ``uavtrack.vision.FrontEnd``), used for :class:`uavtrack.flight.ImageFrame` frames.
    ``on_event`` is called with each :class:`CompanionEvent` as it happens (e.g. to print it).
    """

    def __init__(
        self,
        config: CompanionConfig,
        scenario: Scenario,
        *,
        connection: Any = None,
        on_event: Callable[[CompanionEvent], None] | None = None,
    ) -> None:
        if not isinstance(config, CompanionConfig):
            raise TypeError(f"config must be a CompanionConfig, got {type(config).__name__}")
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a uavtrack.Scenario, got {type(scenario).__name__}")
        self.config = config
        self.scenario = scenario
        self._on_event = on_event
        self._controller = flight.SupervisedController(scenario.to_config())
        self._imu = flight.ImuBuffer(config.max_gap_s, config.max_offset_s, config.max_latency_s)
        self._ranges = flight.RangeBuffer(max_offset_s=config.range_max_age_s)
        self._positions = _Vectors(config.range_max_age_s)
        self._clock = flight.ClockOffset()
        self.conn = (
            connection
            if connection is not None
            else connect(config.connect, config.source_system, config.source_component)
        )
        self.report = CompanionReport()
        self._start = time.monotonic()
        self._target: tuple[int, int] | None = None
        self._autopilot: int | None = None
        self._mode: flight.VehicleMode | None = None
        self._engaged = False
        self._first_command_t: float | None = None  # exposure times (vehicle clock)
        self._first_frame_t: float | None = None
        self._last_vehicle_wall = -math.inf
        self._last_heartbeat_sent = -math.inf
        self._vehicle_t = math.nan
        self._last_exposure: float | None = None
        self._warned: set[str] = set()

    # --- log ----------------------------------------------------------------------------
    def _now(self) -> float:
        return time.monotonic() - self._start

    def _event(self, kind: str, detail: str = "") -> None:
        event = CompanionEvent(self._now(), self._vehicle_t, kind, detail)
        self.report.events.append(event)
        if self._on_event is not None:
            self._on_event(event)

    def _event_once(self, kind: str, detail: str = "") -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            self._event(kind, detail)

    def _stop(self, reason: str, detail: str = "") -> None:
        self.report.stop_reason = reason
        self._event("stopped", f"{reason}: {detail}" if detail else reason)

    # --- link ---------------------------------------------------------------------------
    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "HEARTBEAT":
            if msg.autopilot == flight.MAV_AUTOPILOT_INVALID or msg.type in (
                mavlink.MAV_TYPE_GCS,
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
            ):
                return  # a ground station or another companion
            if self._target is None:
                self._target = src
                self._autopilot = msg.autopilot
                self._event("connected", f"system {src[0]} component {src[1]} autopilot {msg.autopilot}")
            if src != self._target:
                return
            mode = flight.decode_mode(msg.autopilot, msg.base_mode, msg.custom_mode)
            if self._mode is None or mode != self._mode:
                self._event("mode", f"{mode.name} ({'armed' if mode.armed else 'disarmed'})")
            self._mode = mode
        if self._target is None or src[0] != self._target[0]:
            return
        self._last_vehicle_wall = time.monotonic()
        self.report.messages_received[kind] += 1
        if kind == "ATTITUDE":
            t = msg.time_boot_ms / 1000.0
            self._imu.push(t, (msg.roll, msg.pitch, msg.yaw), (msg.rollspeed, msg.pitchspeed, msg.yawspeed))
            self._clock.update(t, time.monotonic())
            self._vehicle_t = t
        elif kind == "DISTANCE_SENSOR":
            if msg.orientation != flight.MAV_SENSOR_ROTATION_PITCH_270:
                return
            valid = msg.min_distance <= msg.current_distance <= msg.max_distance
            self._ranges.push(msg.time_boot_ms / 1000.0, msg.current_distance / 100.0 if valid else math.nan)
        elif kind == "LOCAL_POSITION_NED":
            self._positions.push(msg.time_boot_ms / 1000.0, np.array([msg.x, msg.y, msg.z]))

    def _drain(self) -> None:
        while True:
            msg = self.conn.recv_msg()
            if msg is None:
                return
            self._handle(msg)

    def _heartbeat(self) -> None:
        now = time.monotonic()
        if now - self._last_heartbeat_sent >= self.config.heartbeat_period_s:
            self.conn.mav.heartbeat_send(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                mavlink.MAV_AUTOPILOT_INVALID,
                0,
                0,
                mavlink.MAV_STATE_ACTIVE,
            )
            self._last_heartbeat_sent = now

    def _wait_heartbeat(self) -> bool:
        deadline = time.monotonic() + self.config.connect_timeout_s
        while self._target is None:
            self._heartbeat()
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.conn.select(min(remaining, 0.05))
            self._drain()
        return True

    # --- the loop -----------------------------------------------------------------------
    def run(self, frames: Any, front_end: Any = None) -> CompanionReport:
        """Fly until a stop condition (see the module docstring); returns the report."""
        poll = _frame_poller(frames)
        cfg = self.config
        self._start = time.monotonic()
        self.report.started_monotonic = self._start
        try:
            if not self._wait_heartbeat():
                self._stop("no_heartbeat", f"no HEARTBEAT from a vehicle within {cfg.connect_timeout_s:g} s")
                return self.report
            while True:
                self._drain()
                now = time.monotonic()
                if now - self._start >= cfg.duration_s:
                    self._stop("duration_reached", f"{cfg.duration_s:g} s")
                    break
                if (
                    cfg.max_messages is not None
                    and sum(self.report.messages_received.values()) >= cfg.max_messages
                ):
                    self._stop("message_limit", f"{cfg.max_messages} messages")
                    break
                if now - self._last_vehicle_wall > cfg.vehicle_timeout_s:
                    self._event(
                        "vehicle_timeout",
                        f"no message from the vehicle for {now - self._last_vehicle_wall:.3f} s",
                    )
                    self._stop("vehicle_timeout")
                    break
                if cfg.output == "attitude" and not self._mode_ok():
                    break
                self._heartbeat()
                frame = poll(0.01)
                if frame is _END:
                    self._stop("frames_ended")
                    break
                if frame is None:
                    continue
                self.report.frames += 1
                if not self._process(frame, front_end):
                    break
                if cfg.max_frames is not None and self.report.frames >= cfg.max_frames:
                    self._stop("frame_limit", f"{cfg.max_frames} frames")
                    break
        finally:
            self.report.wall_duration_s = time.monotonic() - self._start
        return self.report

    def _mode_ok(self) -> bool:
        mode = self._mode
        if mode is not None and mode.accepts_attitude and not self._engaged:
            self._engaged = True
            self._event("engaged", mode.name)
        if self._engaged and (mode is None or not mode.accepts_attitude):
            name = "unknown" if mode is None else f"{mode.name}{'' if mode.armed else ', disarmed'}"
            self._event("mode_left", f"the vehicle left attitude control: {name}")
            self._stop("mode_left")
            return False
        if (
            not self._engaged
            and self._first_command_t is not None
            and self._last_exposure is not None
            and self._last_exposure - self._first_command_t > self.config.engage_timeout_s
        ):
            self._event(
                "not_engaged", f"no OFFBOARD / GUIDED_NOGPS within {self.config.engage_timeout_s:g} s"
            )
            self._stop("not_engaged")
            return False
        return True

    def _drop(self, reason: str) -> None:
        self.report.frames_dropped[reason] += 1
        self._event_once(f"frame_{reason}", "frames are dropped, not paired with older data")

    def _process(self, frame: Any, front_end: Any) -> bool:
        """One frame; False when the run must stop."""
        taken = time.monotonic()
        features, flow = _measure(frame, front_end)
        times = self._vehicle_times(frame)
        if times is None:
            self._drop("no_clock")
            return True
        exposure, arrival = times
        self._wait_for_imu(exposure, arrival)
        pairing = self._imu.pair(exposure, arrival)
        if not pairing.ok:
            self._drop(pairing.status)
            return True
        if self._last_exposure is None:
            dt = 1.0 / self.scenario.camera_rate_hz
        else:
            dt = exposure - self._last_exposure
        self._last_exposure = exposure
        if self._first_frame_t is None:
            self._first_frame_t = exposure
        height = self._ranges.height_at(exposure, pairing.rpy)
        step = self._controller.step(features, flow, pairing.rpy, pairing.body_rates, height, dt)
        self.report.exposure_s.append(exposure)
        self.report.modes.append(step.mode)
        self.report.estimates.append((step.delta_xi, step.delta_v))
        for kind in ("target_lost", "target_reacquired", "target_acquired"):
            if getattr(step, kind):
                self._event(kind, f"{step.features_used} features used, {step.features_rejected} rejected")
        if step.status != "ok":
            self._drop("no_altimeter")
            return True
        verdict = self._tracking_verdict(step, exposure)
        if verdict is not None:
            return verdict
        if self.config.output == "attitude":
            self._drain()  # a HEARTBEAT with a new mode may have come while this frame was computed
            if not self._mode_ok():
                return False
            self._send_attitude(step, exposure)
        elif not self._send_landing_target(step, exposure, pairing.rpy):
            return True
        sent = time.monotonic()
        self.report.command_exposure_s.append(exposure)
        self.report.command_wall_s.append(sent - self._start)
        self.report.step_time_s.append(sent - taken)
        if self._first_command_t is None:
            self._first_command_t = exposure
        return True

    def _vehicle_times(self, frame: Any) -> tuple[float, float | None] | None:
        """The frame's exposure and arrival times on the vehicle clock; None while a local
        frame clock cannot be mapped yet."""
        exposure, arrival = frame.exposure_time_s, frame.arrival_time_s
        if self.config.frame_clock == "local":
            if not self._clock.valid:
                return None
            exposure = self._clock.to_vehicle(exposure)
            arrival = None if arrival is None else self._clock.to_vehicle(arrival)
        return exposure, arrival

    def _wait_for_imu(self, exposure: float, arrival: float | None) -> None:
        """The ATTITUDE of this exposure may still be in the socket or on its way: wait for a
        sample at or after the exposure (up to imu_wait_s) before settling for an older one."""
        self._drain()
        deadline = time.monotonic() + self.config.imu_wait_s
        while _should_wait(self._imu.peek(exposure, arrival)):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            self.conn.select(remaining)
            self._drain()

    def _tracking_verdict(self, step: Any, exposure: float) -> bool | None:
        """Before the first sighting and after a loss beyond the hold time: what ``_process``
        returns instead of sending (True: drop the frame, False: stop), or None to send."""
        cfg = self.config
        if not self._controller.ever_tracked:
            assert self._first_frame_t is not None
            if exposure - self._first_frame_t > cfg.acquire_timeout_s:
                self._event("target_not_acquired", f"not seen within {cfg.acquire_timeout_s:g} s")
                self._stop("target_not_acquired")
                return False
            if not cfg.search_before_acquisition:
                self._drop("target_not_seen_yet")
                return True
            self._event_once(
                "searching", "target not seen yet: flying the supervisor's search (level, climb)"
            )
        elif step.mode == "search":
            self._event(
                "vision_lost",
                f"target lost for {self._controller.time_lost_s:.3f} s, beyond the hold time "
                f"{self.scenario.loss_hold_time_s:g} s",
            )
            self._stop("vision_lost")
            return False
        return None

    def _target_ids(self) -> tuple[int, int]:
        assert self._target is not None
        return self._target

    def _send_attitude(self, step: Any, exposure: float) -> None:
        q, thrust = flight.attitude_setpoint(
            step.attitude_cmd, step.thrust, self.scenario.nominal_mass_kg, self.config.hover_throttle
        )
        sysid, compid = self._target_ids()
        self.conn.mav.set_attitude_target_send(
            _ms(exposure),
            sysid,
            compid,
            flight.ATTITUDE_TARGET_TYPEMASK_BODY_RATES_IGNORE,
            [float(x) for x in q],
            0.0,
            0.0,
            0.0,
            float(thrust),
        )

    def _send_landing_target(self, step: Any, exposure: float, rpy: np.ndarray) -> bool:
        if not step.estimates_valid:
            self._drop("no_estimate")  # hold mode: nothing measured this frame
            return False
        if self.config.output == "px4":
            position = self._positions.at(exposure)
            if position is None:
                self._drop("no_local_position")
                return False
            lt = flight.landing_target(step.rho_V, rpy, "px4", position)
        else:
            lt = flight.landing_target(step.rho_V, rpy, "ardupilot")
        size = 2.0 * math.atan(step.radius_px / self.scenario.focal_px)
        x, y, z = (float(v) for v in lt.position)
        self.conn.mav.landing_target_send(
            round(exposure * 1e6),
            0,
            lt.frame,
            lt.angle_x,
            lt.angle_y,
            lt.distance,
            size,
            size,
            x,
            y,
            z,
            [0.0, 0.0, 0.0, 0.0],
            lt.type,
            int(lt.position_valid),
        )
        return True


def _measure(frame: Any, front_end: Any) -> tuple[Any, Any]:
    """The features and flow of a frame: its own, or the front end's from its image."""
    if isinstance(frame, flight.ImageFrame):
        if front_end is None:
            raise TypeError("an ImageFrame needs a front_end with process(image, t)")
        seen = front_end.process(frame.image, frame.exposure_time_s)
        return seen.features_px, seen.flow_px
    return frame.features_px, frame.flow_px


def _should_wait(pairing: Any) -> bool:
    """A newer IMU sample could still improve this pairing."""
    return pairing.status in ("too_new", "no_samples") or (pairing.status == "nearest" and pairing.offset < 0)


def _ms(t_s: float) -> int:
    return round(t_s * 1000.0) & 0xFFFFFFFF
