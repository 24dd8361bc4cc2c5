"""The companion flying the vehicle double over real UDP MAVLink on 127.0.0.1 (lockstep).

- the hover reaches the in-process run's steady state (uavtrack.simulate of the same scenario);
- killing the double's stream, hiding the target and switching the vehicle out of offboard
  each stop the companion's commands within 0.5 s, with an event in its log;
- LANDING_TARGET reports decode to the true target (PX4) and line of sight (ArduPilot);
- the companion waits for OFFBOARD, and gives up when it never comes.
Skipped without pymavlink.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import presets

pytest.importorskip("pymavlink", reason="the loopback needs pymavlink (pip install 'uavtrack[mavlink]')")

from uavtrack.mavlink import cli, run_loopback

# The hover with the field of view enforced, from where the whole target is in view at once
# (from the paper's (1, 0.8, -4) the in-process run itself loses the target in a 160 x 120 image).
HOVER = presets.hover(enforce_fov=True, initial_position=(0.4, 0.3, -3.5), duration_s=20.0)


@pytest.fixture(scope="module")
def hover_runs():
    return run_loopback(HOVER), ut.simulate(HOVER)


def test_loopback_hover_reaches_the_in_process_steady_state(hover_runs):
    lb, ref = hover_runs
    assert lb.status == "ok" and ref.status == "ok"
    r = lb.result
    assert r.t.shape == ref.t.shape
    np.testing.assert_allclose(r.t, ref.t)
    # The same trajectory: float32 angles and centimetre ranges are all MAVLink changes.
    assert np.max(np.abs(r.position - ref.position)) < 0.02
    a, b = ut.steady_state(r), ut.steady_state(ref)
    for axis in "xyz":
        for stat in ("mean", "amplitude", "accuracy"):
            x, y = getattr(a[axis], stat), getattr(b[axis], stat)
            assert abs(x - y) <= max(0.02 * abs(y), 5e-4), (axis, stat, x, y)
    assert lb.companion.frames == 2001 and not lb.companion.frames_dropped


def test_before_the_first_sighting_the_companion_flies_the_search_as_in_process():
    # From here the target is not wholly in view at first: the supervisor levels and climbs.
    scenario = HOVER.replace(initial_position=(0.3, 0.2, -2.5), duration_s=3.0)
    lb, ref = run_loopback(scenario), ut.simulate(scenario)
    assert lb.status == "ok" and "searching" in lb.companion.event_kinds()
    acquired = next(e for e in lb.companion.events if e.kind == "target_acquired")
    assert (
        acquired.t_vehicle == pytest.approx(ref.events[0]["t"]) and ref.events[0]["kind"] == "target_acquired"
    )
    assert np.max(np.abs(lb.result.position - ref.position)) < 0.02
    quiet = run_loopback(scenario.replace(duration_s=0.5), companion={"search_before_acquisition": False})
    assert quiet.companion.frames_dropped["target_not_seen_yet"] == 51 and not quiet.companion.command_wall_s


def test_loopback_reports_rates_and_latency(hover_runs):
    lb, _ = hover_runs
    s = lb.summary()
    json.dumps(s)  # plain JSON
    wire = s["wire"]
    assert wire["vehicle_received"]["SET_ATTITUDE_TARGET"]["per_sim_s"] == pytest.approx(100, rel=0.01)
    for kind in ("ATTITUDE", "DISTANCE_SENSOR", "HEARTBEAT"):
        assert wire["companion_received"][kind]["count"] > 0
    assert wire["companion_received"]["HEARTBEAT"]["per_sim_s"] == pytest.approx(1, rel=0.1)
    latency = s["latency_ms"]["command"]
    assert latency["count"] == 2001 and 0 < latency["p50"] < latency["max"] < 1000
    assert s["steady_state"]["z"]["mean"] == pytest.approx(ut.steady_state(lb.result)["z"].mean)
    assert s["real_time_factor"] > 1  # lockstep runs faster than real time


SHORT = HOVER.replace(duration_s=8.0)


def stopped_within(lb, t_fault, kind):
    """The companion's last command came from a frame within 0.5 s of the fault, and the log
    says why it stopped."""
    c = lb.companion
    assert kind in c.event_kinds(), c.event_kinds()
    assert c.stop_reason == kind
    assert lb.vehicle.commands_t_s, "no command ever arrived"
    assert max(lb.vehicle.commands_t_s) <= t_fault + 0.5
    assert max(c.command_exposure_s) <= t_fault + 0.5
    return c


def test_a_killed_vehicle_stream_stops_the_commands():
    lb = run_loopback(SHORT, vehicle={"kill_stream_at_s": 3.0})
    c = stopped_within(lb, 3.0, "vehicle_timeout")
    kill = lb.vehicle.kill_wall_s
    assert kill is not None
    # In wall time: no command sent after the kill, the timeout logged within 0.5 s of it.
    assert c.started_monotonic + c.command_wall_s[-1] <= kill + 0.5
    timeout = next(e for e in c.events if e.kind == "vehicle_timeout")
    assert 0 <= c.started_monotonic + timeout.t_wall - kill <= 0.5
    assert c.frames_dropped  # frames newer than the last ATTITUDE were dropped, not flown on


def test_a_vision_loss_stops_the_commands():
    lb = run_loopback(SHORT, vehicle={"hide_target_at_s": 5.0})
    c = stopped_within(lb, 5.0, "vision_lost")
    assert "target_lost" in c.event_kinds()
    assert max(c.command_exposure_s) >= 5.0  # it flew the supervisor's hold in between


def test_a_mode_change_stops_the_commands():
    lb = run_loopback(SHORT, vehicle={"mode_change_at_s": 4.0})
    c = stopped_within(lb, 4.0, "mode_left")
    assert max(lb.vehicle.commands_t_s) < 4.0  # the HEARTBEAT came with the frame of 4.0 s
    assert "POSCTL" in next(e.detail for e in c.events if e.kind == "mode_left")


def test_the_double_fails_safe_when_the_commands_stop():
    lb = run_loopback(
        SHORT, vehicle={"mode_change_at_s": 99.0, "hide_target_at_s": 3.0, "offboard_loss_s": 0.5}
    )
    kinds = [k for _, k, _ in lb.vehicle.events]
    assert "mode" in kinds  # offboard loss: the double left offboard and held on its own
    t_loss = next(t for t, k, d in lb.vehicle.events if k == "mode")
    assert t_loss == pytest.approx(max(lb.vehicle.commands_t_s) + 0.51, abs=0.011)
    assert lb.vehicle.plant_status == "ok"


def test_landing_target_px4_reports_the_true_target_position():
    lb = run_loopback(HOVER.replace(duration_s=2.0), output="px4")
    reports = lb.vehicle.landing_targets
    assert len(reports) >= 190
    for _, fields, target, _, _ in reports:
        assert fields["frame"] == 1 and fields["position_valid"] == 1
        # Centimetre range readings scale the measured offset by < 0.5 cm / 3.5 m.
        np.testing.assert_allclose([fields["x"], fields["y"], fields["z"]], target, atol=0.01)


def test_landing_target_ardupilot_reports_the_body_line_of_sight(ref):
    lb = run_loopback(HOVER.replace(duration_s=2.0), output="ardupilot", autopilot="ardupilot")
    reports = lb.vehicle.landing_targets
    assert len(reports) >= 190
    for _, f, target, position, rpy in reports:
        assert f["frame"] == 12 and f["position_valid"] == 0
        los = np.array([-math.tan(f["angle_y"]), math.tan(f["angle_x"]), 1.0])
        c_p = ref.camera_points(target, position, ref.euler_to_r(rpy))[0]
        # Reported for the exposure, checked one camera period later at most: 2 mrad.
        assert np.linalg.norm(los / np.linalg.norm(los) - c_p / np.linalg.norm(c_p)) < 2e-3
        assert f["distance"] == pytest.approx(np.linalg.norm(c_p), abs=0.02)


def test_the_companion_streams_before_offboard_and_gives_up_without_it():
    lb = run_loopback(SHORT.replace(duration_s=3.0), vehicle={"engage_after_s": 0.5})
    kinds = lb.companion.event_kinds()
    assert lb.status == "ok" and "engaged" in kinds
    engaged = next(e for e in lb.companion.events if e.kind == "engaged")
    assert engaged.t_vehicle == pytest.approx(0.5, abs=0.02)
    never = run_loopback(
        SHORT.replace(duration_s=3.0), vehicle={"engage_after_s": 99.0}, companion={"engage_timeout_s": 1.0}
    )
    assert never.companion.stop_reason == "not_engaged"
    assert max(never.companion.command_exposure_s) <= 1.0 + 0.011


def test_images_go_through_the_front_end():
    # A stand-in for a rendered camera and a feature tracker: the "image" carries the ideal
    # features, the front end reads them back. The flight is the ideal camera's.
    from types import SimpleNamespace

    from uavtrack.flight import ImageFrame
    from uavtrack.mavlink.vehicle import LoopbackCamera

    class ImageCamera:
        def __init__(self):
            self.ideal = LoopbackCamera(HOVER)

        def frame(self, double, t, hidden=False):
            f = self.ideal.frame(double, t, hidden)
            return ImageFrame(f.exposure_time_s, (f.features_px, f.flow_px), f.arrival_time_s)

    class FrontEnd:
        calls = 0

        def process(self, image, t):
            FrontEnd.calls += 1
            return SimpleNamespace(features_px=image[0], flow_px=image[1])

    short = HOVER.replace(duration_s=1.0)
    lb = run_loopback(short, camera=ImageCamera(), front_end=FrontEnd())
    ideal = run_loopback(short)
    assert lb.status == "ok" and FrontEnd.calls == 101
    np.testing.assert_array_equal(lb.result.position, ideal.result.position)
    with pytest.raises(TypeError, match="camera must be"):
        run_loopback(short, camera=42)


def test_cli_loopback_json(capsys):
    parser = argparse.ArgumentParser()
    cli.add_cli_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["loopback", "hover", "--duration", "1", "--json", "--compare"])
    code = args.handler(args)
    out = json.loads(capsys.readouterr().out)
    # The paper's hover start with the field of view off: tracked from the first frame.
    assert code == 0 and out["status"] == "ok" and out["frames"] == 101
    assert out["in_process"]["max_position_difference_m"] < 0.02
    assert set(out["wire"]) == {"vehicle_received", "companion_received"}


def test_cli_companion_gives_up_without_a_vehicle(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    cli.add_cli_parser(parser.add_subparsers(dest="command"))
    features = tmp_path / "frames.jsonl"
    features.write_text("")
    log = tmp_path / "log.json"
    args = parser.parse_args(
        [
            "companion",
            "--connect",
            "udpin:127.0.0.1:0",
            "--connect-timeout",
            "0.2",
            "--features",
            str(features),
        ]
        + ["--log", str(log), "--json"]
    )
    code = args.handler(args)
    assert code == 1
    report = json.loads(log.read_text())
    assert report["stop_reason"] == "no_heartbeat"
    assert json.loads(capsys.readouterr().out)["stop_reason"] == "no_heartbeat"
    bad = parser.parse_args(
        ["companion", "--connect", "udpin:127.0.0.1:0", "--log", str(tmp_path / "no" / "x.json")]
    )
    assert bad.handler(bad) == 3


def test_loopback_hover_real_matches_the_in_process_run_with_the_same_sensors():
    from uavtrack.mavlink.loopback import in_process_equivalent

    scenario = ut.presets.hover_real(duration_s=20)
    lb = run_loopback(scenario)
    ref = ut.simulate(in_process_equivalent(scenario))
    assert lb.status == "ok" and ref.status == "ok"
    assert np.max(np.abs(lb.result.position - ref.position)) < 0.02
    a, b = ut.steady_state(lb.result), ut.steady_state(ref)
    for axis in "xyz":
        for stat in ("amplitude", "accuracy"):
            x, y = getattr(a[axis], stat), getattr(b[axis], stat)
            assert abs(x - y) <= max(0.02 * abs(y), 5e-4), (axis, stat, x, y)
