"""MAVLink encoding of the set-points (pymavlink's own encoder and decoder), and the extra's
absence. Skipped without pymavlink (the extra uavtrack[mavlink])."""

from __future__ import annotations

import importlib
import math
import subprocess
import sys

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import flight

pytest.importorskip("pymavlink", reason="the MAVLink tests need pymavlink (pip install 'uavtrack[mavlink]')")

from uavtrack.mavlink._link import mavlink, mavutil


def roundtrip(msg):
    """Pack with pymavlink's encoder, parse with a fresh decoder (MAVLink 2)."""
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    buf = msg.pack(sender)
    receiver = mavlink.MAVLink(None)
    out = receiver.parse_char(bytearray(buf))
    assert out is not None and out.get_type() == msg.get_type()
    assert buf[0] == 0xFD  # MAVLink 2 framing: LANDING_TARGET's extension fields survive
    return out


def test_set_attitude_target_roundtrip_loses_nothing_beyond_float32(rng):
    for rpy in np.column_stack(
        [rng.uniform(-0.8, 0.8, 200), rng.uniform(-0.8, 0.8, 200), rng.uniform(-np.pi, np.pi, 200)]
    ):
        thrust_N = rng.uniform(5, 40)
        q, thrust = ut.attitude_setpoint(rpy, thrust_N, nominal_mass_kg=2.1, hover_throttle=0.45)
        msg = mavlink.MAVLink_set_attitude_target_message(
            1234, 1, 1, flight.ATTITUDE_TARGET_TYPEMASK_BODY_RATES_IGNORE, list(q), 0.0, 0.0, 0.0, thrust
        )
        out = roundtrip(msg)
        assert out.type_mask == 0b111 and out.time_boot_ms == 1234
        np.testing.assert_array_equal(np.asarray(out.q, dtype=np.float32), q.astype(np.float32))
        assert np.float32(out.thrust) == np.float32(thrust)
        # Decoded, the set-point means the same attitude and force to float32 precision.
        back = ut.euler_from_quaternion(out.q)
        assert abs(math.remainder(back[2] - rpy[2], 2 * math.pi)) < 1e-6
        np.testing.assert_allclose(back[:2], rpy[:2], atol=1e-6)
        assert ut.thrust_from_normalized(out.thrust, 2.1, 0.45) == pytest.approx(
            min(thrust_N, 2.1 * 9.81 / 0.45), rel=1e-6
        )


def landing_target_message(lt, t_us=5_000_000, size=0.1):
    x, y, z = (float(v) for v in lt.position)
    return mavlink.MAVLink_landing_target_message(
        t_us,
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
        [0, 0, 0, 0],
        lt.type,
        int(lt.position_valid),
    )


def test_landing_target_for_px4_decodes_to_local_ned_position(ref):
    xi, rpy, target = np.array([1.5, -2.0, -3.0]), np.array([0.1, -0.05, 2.0]), np.array([1.2, -1.7, 0.0])
    lt = ut.landing_target(ref.rz(rpy[2]).T @ (target - xi), rpy, "px4", xi)
    out = roundtrip(landing_target_message(lt))
    # What PX4's MavlinkReceiver::handle_message_landing_target checks and reads.
    assert out.frame == mavlink.MAV_FRAME_LOCAL_NED and out.position_valid == 1
    np.testing.assert_allclose([out.x, out.y, out.z], target, atol=1e-6)
    assert out.type == mavlink.LANDING_TARGET_TYPE_VISION_OTHER and out.time_usec == 5_000_000


def test_landing_target_for_ardupilot_decodes_to_body_angles(ref):
    xi, rpy, target = np.array([0.0, 0.0, -2.5]), np.array([0.08, -0.12, -1.0]), np.array([0.4, -0.3, 0.0])
    lt = ut.landing_target(ref.rz(rpy[2]).T @ (target - xi), rpy, "ardupilot")
    out = roundtrip(landing_target_message(lt))
    # AC_PrecLand_MAVLink::handle_msg: BODY_FRD, position_valid 0 -> the angles and distance.
    assert out.frame == mavlink.MAV_FRAME_BODY_FRD and out.position_valid == 0
    los = np.array([-math.tan(out.angle_y), math.tan(out.angle_x), 1.0])
    c_p = ref.camera_points(target, xi, ref.euler_to_r(rpy))[0]
    np.testing.assert_allclose(los / np.linalg.norm(los), c_p / np.linalg.norm(c_p), atol=1e-6)
    assert out.distance == pytest.approx(np.linalg.norm(c_p), rel=1e-6)


def test_flight_constants_are_mavlinks():
    assert flight.MAV_FRAME_LOCAL_NED == mavlink.MAV_FRAME_LOCAL_NED
    assert flight.MAV_FRAME_BODY_FRD == mavlink.MAV_FRAME_BODY_FRD
    assert flight.MAV_SENSOR_ROTATION_PITCH_270 == mavlink.MAV_SENSOR_ROTATION_PITCH_270
    assert flight.MAV_AUTOPILOT_PX4 == mavlink.MAV_AUTOPILOT_PX4
    assert flight.MAV_AUTOPILOT_ARDUPILOTMEGA == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert flight.MAV_MODE_FLAG_SAFETY_ARMED == mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert flight.ATTITUDE_TARGET_TYPEMASK_BODY_RATES_IGNORE == (
        mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
        | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
        | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
    )
    assert ut._core.LandingTarget is flight.LandingTarget


def test_mode_names_agree_with_pymavlink():
    for number, name in flight.ARDUCOPTER_MODES.items():
        assert mavutil.mode_mapping_acm[number] == name
    for main, name in flight.PX4_MAIN_MODES.items():
        if main != 4:  # AUTO is named by its sub mode in pymavlink
            assert mavutil.interpret_px4_mode(1 | 128, flight.px4_custom_mode(main)) == name


def test_frame_sources_poll_objects_callables_and_iterables():
    from uavtrack.mavlink.companion import _END, _frame_poller

    frames = [flight.Frame(0.01 * k, np.zeros((4, 2)), np.zeros((4, 2))) for k in range(3)]
    poll = _frame_poller(iter(frames))
    assert [poll(0.0) for _ in range(4)] == [*frames, _END]
    pending = list(frames)
    poll = _frame_poller(lambda: pending.pop(0) if pending else None)
    assert poll(0.0) is frames[0] and [poll(0.0), poll(0.0), poll(0.0)] == [frames[1], frames[2], None]

    class Source:
        def poll(self, timeout):
            raise StopIteration

    assert _frame_poller(Source())(0.01) is _END
    with pytest.raises(TypeError, match="frames must have poll"):
        _frame_poller(42)


def test_without_pymavlink_the_import_error_names_the_extra(monkeypatch):
    for name in [
        m for m in sys.modules if m == "pymavlink" or m.startswith(("pymavlink.", "uavtrack.mavlink."))
    ]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "pymavlink", None)  # import pymavlink -> ImportError
    import uavtrack.mavlink as pkg  # the package itself imports (the CLI needs it)

    with pytest.raises(ImportError) as info:
        pkg.Companion  # noqa: B018
    message = str(info.value)
    assert "\n" not in message and "uavtrack[mavlink]" in message
    with pytest.raises(ImportError, match=r"pip install 'uavtrack\[mavlink\]'"):
        importlib.import_module("uavtrack.mavlink.loopback")


def test_cli_without_pymavlink_says_which_extra_in_one_line():
    code = (
        "import sys; sys.modules['pymavlink'] = None\n"
        "import argparse\n"
        "from uavtrack.mavlink import cli\n"
        "p = argparse.ArgumentParser(); sub = p.add_subparsers(dest='command')\n"
        "cli.add_cli_parser(sub)\n"
        "args = p.parse_args(['loopback', 'hover', '--duration', '1'])\n"
        "sys.exit(args.handler(args))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 4  # EXIT_MISSING_EXTRA
    assert done.stderr.strip().splitlines() == [
        "uavtrack: error: uavtrack.mavlink needs pymavlink: pip install 'uavtrack[mavlink]'"
    ]
