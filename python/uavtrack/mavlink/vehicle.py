"""The loopback vehicle: a test double of a flight controller, and its camera.

:class:`VehicleDoubleLink` wraps ``uavtrack._core.VehicleDouble`` (uavtrack's own plant, RK4 at
the plant rate, and attitude loop, stepped in C++ between commands) with a MAVLink link on
127.0.0.1 that behaves as PX4 in offboard attitude mode does, as far as a companion can tell:
it streams HEARTBEAT (1 Hz of simulated time, and at once on a mode change), ATTITUDE,
DISTANCE_SENSOR (downward, slant range in cm) and LOCAL_POSITION_NED at the camera rate with
time_boot_ms on the simulated clock; it tracks the quaternion of each SET_ATTITUDE_TARGET with
uavtrack's attitude loop and maps the normalised thrust back with the same hover throttle; when
the set-points stop for ``offboard_loss_s`` of simulated time it leaves offboard (PX4's
COM_OF_LOSS_T) and holds on its own (it damps its velocity: a stand-in for the autopilot's
position mode, without a position estimate). It is not PX4: no estimator, no mixer limits, no
rate controller, no parameter protocol.

The run is lockstep and deterministic: for each camera frame the double sends its telemetry,
hands the camera frame to the companion, waits for the command stamped with that frame's time
and then advances the plant one camera period (10 plant steps at 1 kHz, in C++). The step order
within a plant step is simulate()'s (gyro sample, camera frame, attitude loop, record, RK4), so a
loopback run reproduces the in-process one up to what MAVLink rounds (float32 angles, the
rangefinder's centimetres).
"""

from __future__ import annotations

import contextlib
import math
import queue
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavtrack import _core, flight
from uavtrack.mavlink._link import MAV_COMP_ID_AUTOPILOT1, connect, mavlink
from uavtrack.scenario import Scenario

AUTOPILOTS = ("px4", "ardupilot")


def camera_of(scenario: Scenario) -> _core.Camera:
    """The scenario's camera intrinsics and field-of-view switch as a uavtrack.Camera."""
    return scenario.camera()


class LoopbackCamera:
    """The loopback's camera: projects the target through the double's true state with the
    compiled core's pinhole model (uavtrack.observe), optionally with the scenario's pixel and
    optic-flow noise (seeded). Features outside the view (field of view enforced) are NaN."""

    def __init__(self, scenario: Scenario, *, noise: bool = False, seed: int = 0) -> None:
        self.camera = camera_of(scenario)
        self.pixel_std = scenario.pixel_std_px if noise else 0.0
        self.flow_std = scenario.flow_std_px_s if noise else 0.0
        self._rng = np.random.default_rng(seed)

    def frame(self, double: Any, exposure_s: float, hidden: bool = False) -> flight.Frame:
        points, velocities = double.target()
        m = _core.observe(
            points, double.position, double.rpy, double.velocity, double.body_rates, velocities, self.camera
        )
        px, flow = np.array(m.px), np.array(m.px_rate)
        if self.pixel_std > 0:
            px = px + self._rng.normal(0.0, self.pixel_std, px.shape)
        if self.flow_std > 0:
            flow = flow + self._rng.normal(0.0, self.flow_std, flow.shape)
        if hidden:
            px[:] = np.nan
            flow[:] = np.nan
        return flight.Frame(exposure_s, px, flow, arrival_time_s=exposure_s)


class QueueFrames:
    """The companion's frame source in the loopback: frames the double publishes.

    It also tells the double when the companion is done with a frame (it asked for the next
    one), so that the lockstep never waits for a command the companion decided not to send.
    """

    def __init__(self, maxsize: int = 16) -> None:
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=maxsize)
        self._ended = False
        self.published = 0  # frames handed over
        self._returned = 0  # frames the companion took
        self.finished = 0  # frames the companion is done with

    def publish(self, frame: flight.Frame | None) -> None:
        """Hand a frame over (None: no more frames); the oldest is dropped when full."""
        while True:
            try:
                self._queue.put_nowait(frame)
                break
            except queue.Full:
                with contextlib.suppress(queue.Empty):
                    self._queue.get_nowait()
        if frame is not None:
            self.published += 1

    def poll(self, timeout: float) -> flight.Frame | None:
        self.finished = self._returned  # asking again: done with every frame taken so far
        if self._ended:
            raise StopIteration
        try:
            frame = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        if frame is None:
            self._ended = True
            raise StopIteration
        self._returned += 1
        return frame


@dataclass
class VehicleReport:
    """What the vehicle double saw.

    Attributes:
        messages_received: {MAVLink type: count} from the companion.
        messages_sent: {MAVLink type: count} to the companion.
        sim_time_s, wall_time_s: simulated and wall time of the run (s).
        command_latency_s: per frame answered, wall time from publishing the frame (after its
            telemetry) to receiving its command (s).
        commands_t_s: simulated times of the frames whose command arrived (s).
        landing_targets: per LANDING_TARGET received, (t_s, message fields dict, true target
            centroid NED, true vehicle position NED, true attitude).
        events: (t_s, kind, detail) of the double (mode changes, offboard loss, injections).
        kill_wall_s: wall time (time.monotonic) at which the stream was killed, if it was.
        plant_status: "ok" or why the plant stopped.
        mode_changes: (t_s, mode name).
    """

    messages_received: Counter = field(default_factory=Counter)
    messages_sent: Counter = field(default_factory=Counter)
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    command_latency_s: list[float] = field(default_factory=list)
    commands_t_s: list[float] = field(default_factory=list)
    landing_targets: list[tuple[float, dict[str, Any], np.ndarray, np.ndarray, np.ndarray]] = field(
        default_factory=list
    )
    events: list[tuple[float, str, str]] = field(default_factory=list)
    kill_wall_s: float | None = None
    plant_status: str = "ok"
    error: str = ""


class VehicleDoubleLink:
    """The double and its MAVLink link (see the module docstring).

    Parameters:
        scenario: the vehicle, disturbance, target, rates and gains (its attitude loop flies the
            received set-points); duration_s: simulated time to fly (default the scenario's).
        url: where to send ("udpout:127.0.0.1:PORT"); only 127.0.0.1 is accepted.
        autopilot: "px4" or "ardupilot" (HEARTBEAT encoding of the modes).
        expect: "attitude" (wait for SET_ATTITUDE_TARGET) or "landing_target".
        frames: the QueueFrames the companion reads.
        camera: the LoopbackCamera.
        command_wait_s: wall time to wait for a frame's command before flying on without it
            (the wait also ends as soon as the companion is done with the frame).
        offboard_loss_s: simulated time without set-points after which offboard is left.
        engage_after_s: None: start in offboard; else start in position hold and enter offboard
            once set-points have streamed for this long (simulated time), as PX4 requires.
        kill_stream_at_s, mode_change_at_s, hide_target_at_s: fault injections (simulated time):
            stop all telemetry (the vehicle and camera go on), switch out of offboard (a pilot's
            mode switch), hide the target from the camera.
        wall_timeout_s: the run stops after this much wall time whatever happens.
    """

    def __init__(
        self,
        scenario: Scenario,
        url: str,
        frames: QueueFrames,
        camera: LoopbackCamera,
        *,
        duration_s: float | None = None,
        autopilot: str = "px4",
        expect: str = "attitude",
        hover_throttle: float = 0.5,
        command_wait_s: float = 1.0,
        offboard_loss_s: float = 1.0,
        engage_after_s: float | None = None,
        kill_stream_at_s: float | None = None,
        mode_change_at_s: float | None = None,
        hide_target_at_s: float | None = None,
        heartbeat_period_s: float = 1.0,
        range_limits_m: tuple[float, float] = (0.1, 40.0),
        wall_timeout_s: float = 120.0,
    ) -> None:
        if autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot must be 'px4' or 'ardupilot', got {autopilot!r}")
        if expect not in ("attitude", "landing_target"):
            raise ValueError(f"expect must be 'attitude' or 'landing_target', got {expect!r}")
        host = url.split(":")[1] if url.count(":") == 2 else ""
        if host != "127.0.0.1":
            raise ValueError(f"the vehicle double talks to 127.0.0.1 only, got url {url!r}")
        self.scenario = scenario
        self.duration_s = scenario.duration_s if duration_s is None else float(duration_s)
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"duration_s must be finite and > 0, got {duration_s!r}")
        self.double = _core.VehicleDouble(scenario.to_config(), hover_throttle)
        self.frames = frames
        self.camera = camera
        self.autopilot = autopilot
        self.expect = expect
        self.command_wait_s = command_wait_s
        self.offboard_loss_s = offboard_loss_s
        self.engage_after_s = engage_after_s
        self.kill_stream_at_s = kill_stream_at_s
        self.mode_change_at_s = mode_change_at_s
        self.hide_target_at_s = hide_target_at_s
        self.heartbeat_period_s = heartbeat_period_s
        self.range_limits_m = range_limits_m
        self.wall_timeout_s = wall_timeout_s
        self.companion_done = threading.Event()
        self.report = VehicleReport()
        self.conn = connect(url, 1, MAV_COMP_ID_AUTOPILOT1)
        self._cam_div = round(scenario.plant_rate_hz / scenario.camera_rate_hz)
        self._offboard = engage_after_s is None and expect == "attitude"
        self._hold_yaw = float(scenario.initial_attitude[2])
        self._killed = False
        self._last_heartbeat_t = -math.inf
        self._last_command_t: float | None = None
        self._streaming_since: float | None = None

    # --- MAVLink out --------------------------------------------------------------------
    def _send(self, kind: str, send: Any, *args: Any) -> None:
        if self._killed:
            return
        send(*args)
        self.report.messages_sent[kind] += 1

    def _mode_name(self) -> str:
        if self._offboard:
            return "OFFBOARD" if self.autopilot == "px4" else "GUIDED_NOGPS"
        return "POSCTL" if self.autopilot == "px4" else "LOITER"

    def _heartbeat(self, t: float) -> None:
        base = flight.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | flight.MAV_MODE_FLAG_SAFETY_ARMED
        if self.autopilot == "px4":
            autopilot = flight.MAV_AUTOPILOT_PX4
            custom = flight.px4_custom_mode(flight.PX4_OFFBOARD if self._offboard else 3)
        else:
            autopilot = flight.MAV_AUTOPILOT_ARDUPILOTMEGA
            custom = 20 if self._offboard else 5
        self._send(
            "HEARTBEAT",
            self.conn.mav.heartbeat_send,
            mavlink.MAV_TYPE_QUADROTOR,
            autopilot,
            base,
            custom,
            mavlink.MAV_STATE_ACTIVE,
        )
        self._last_heartbeat_t = t

    def _telemetry(self, t_ms: int) -> None:
        d = self.double
        rpy, rates, pos, vel = d.rpy, d.body_rates, d.position, d.velocity
        self._send("ATTITUDE", self.conn.mav.attitude_send, t_ms, *map(float, rpy), *map(float, rates))
        # A downward rangefinder measures along the body z axis: h / (cos roll cos pitch).
        slant = -pos[2] / max(math.cos(rpy[0]) * math.cos(rpy[1]), 1e-3)
        lo, hi = self.range_limits_m
        cm = round(min(max(slant, 0.0), 655.0) * 100.0)
        self._send(
            "DISTANCE_SENSOR",
            self.conn.mav.distance_sensor_send,
            t_ms,
            int(lo * 100),
            int(hi * 100),
            cm,
            mavlink.MAV_DISTANCE_SENSOR_LASER,
            0,
            flight.MAV_SENSOR_ROTATION_PITCH_270,
            0,
        )
        self._send(
            "LOCAL_POSITION_NED",
            self.conn.mav.local_position_ned_send,
            t_ms,
            *map(float, pos),
            *map(float, vel),
        )

    def _set_mode(self, t: float, offboard: bool, why: str) -> None:
        if offboard == self._offboard:
            return
        self._offboard = offboard
        if not offboard:
            self._hold_yaw = float(self.double.rpy[2])
        self.report.events.append((t, "mode", f"{self._mode_name()}: {why}"))
        self._heartbeat(t)  # at once, as an autopilot does on a mode change

    # --- MAVLink in ---------------------------------------------------------------------
    def _receive(self, t: float, t_ms: int, wait: float) -> bool:
        """Read the companion's messages; True when the command (or report) for this frame came."""
        deadline = time.monotonic() + wait
        answered = False
        while True:
            msg = self.conn.recv_msg()
            if msg is None:
                if answered:
                    return True
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self.companion_done.is_set():
                    return False
                if self.frames.finished >= self.frames.published:
                    # The companion moved on without answering this frame; whatever it sent
                    # for it was sent before, so one more read settles it.
                    deadline = time.monotonic()
                    continue
                self.conn.select(min(remaining, 0.002))
                continue
            kind = msg.get_type()
            if kind == "BAD_DATA":
                continue
            self.report.messages_received[kind] += 1
            if kind == "SET_ATTITUDE_TARGET" and self.expect == "attitude":
                self._command(t, msg)
                answered = answered or msg.time_boot_ms >= t_ms
            elif kind == "LANDING_TARGET" and self.expect == "landing_target":
                self._landing_target(t, msg)
                answered = answered or msg.time_usec >= t_ms * 1000

    def _command(self, t: float, msg: Any) -> None:
        if msg.type_mask & 0b10000000:  # attitude ignored: not what this double flies
            return
        if self._streaming_since is None:
            self._streaming_since = t
        self._last_command_t = t
        if self._offboard:
            self.double.set_command(list(msg.q), msg.thrust)

    def _landing_target(self, t: float, msg: Any) -> None:
        points, _ = self.double.target()
        fields = {name: getattr(msg, name) for name in msg.get_fieldnames()}
        self.report.landing_targets.append(
            (t, fields, points.mean(axis=0), self.double.position, self.double.rpy)
        )

    # --- the run ------------------------------------------------------------------------
    def run(self) -> VehicleReport:
        """Fly the scenario in lockstep with the companion (call in a thread)."""
        d = self.double
        n_frames = round(self.duration_s * self.scenario.camera_rate_hz)
        start = time.monotonic()
        try:
            for j in range(n_frames + 1):
                if time.monotonic() - start > self.wall_timeout_s:
                    self.report.events.append((d.t, "wall_timeout", f"{self.wall_timeout_s:g} s"))
                    break
                t_ms = round(j * 1000.0 / self.scenario.camera_rate_hz)
                t = t_ms / 1000.0
                self._inject(t)
                live = not self.companion_done.is_set()
                if live:
                    if t - self._last_heartbeat_t >= self.heartbeat_period_s:
                        self._heartbeat(t)
                    self._telemetry(t_ms)
                    hidden = self.hide_target_at_s is not None and t >= self.hide_target_at_s
                    self.frames.publish(self.camera.frame(d, t, hidden))
                published = time.monotonic()
                if live and self._receive(t, t_ms, self.command_wait_s):
                    self.report.command_latency_s.append(time.monotonic() - published)
                    self.report.commands_t_s.append(t)
                self._autopilot(t)
                status = d.finish() if j == n_frames else d.advance(self._cam_div)
                if status != "ok":
                    self.report.plant_status = status
                    break
        except Exception as exc:  # reported, then the run ends: the companion sees the silence
            self.report.error = f"{type(exc).__name__}: {exc}"
        finally:
            self.frames.publish(None)
            self.report.sim_time_s = d.t
            self.report.wall_time_s = time.monotonic() - start
            self.conn.close()
        return self.report

    def _inject(self, t: float) -> None:
        if self.kill_stream_at_s is not None and t >= self.kill_stream_at_s and not self._killed:
            self.report.events.append((t, "stream_killed", "no more telemetry from the vehicle"))
            self.report.kill_wall_s = time.monotonic()
            self._killed = True
        if self.mode_change_at_s is not None and t >= self.mode_change_at_s and self._offboard:
            self._set_mode(t, False, "mode switch injected")

    def _autopilot(self, t: float) -> None:
        """The double's own mode logic, between the command and the plant step."""
        streaming = self._last_command_t is not None and t - self._last_command_t <= self.offboard_loss_s
        if self._offboard:
            last = 0.0 if self._last_command_t is None else self._last_command_t
            if t - last > self.offboard_loss_s:
                self._set_mode(t, False, f"no set-point for {t - last:.2f} s (offboard loss)")
        elif (
            self.expect == "attitude"
            and self.engage_after_s is not None
            and self.mode_change_at_s is None
            and streaming
            and self._streaming_since is not None
            and t - self._streaming_since >= self.engage_after_s
        ):
            self._set_mode(t, True, f"set-points streamed for {self.engage_after_s:g} s")
        if not self._offboard or self._last_command_t is None:
            self.double.hold(self._hold_yaw)
