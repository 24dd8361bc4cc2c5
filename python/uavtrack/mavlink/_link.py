"""The one place that imports pymavlink: MAVLink 2 framing and the ardupilotmega dialect (a
superset of common.xml). Importing it without pymavlink raises ImportError in one line."""

from __future__ import annotations

import os

MISSING_EXTRA = "uavtrack.mavlink needs pymavlink: pip install 'uavtrack[mavlink]'"

try:
    from pymavlink import mavutil
except ImportError:  # pragma: no cover - exercised only without the extra
    raise ImportError(MISSING_EXTRA) from None

# LANDING_TARGET's x, y, z, q, type and position_valid are MAVLink 2 extension fields: MAVLink 1
# framing would drop them. pymavlink picks the wire version from MAVLINK20 when the dialect is set.
os.environ["MAVLINK20"] = "1"
mavutil.set_dialect("ardupilotmega")
mavlink = mavutil.mavlink

MAV_COMP_ID_AUTOPILOT1 = mavlink.MAV_COMP_ID_AUTOPILOT1
MAV_COMP_ID_ONBOARD_COMPUTER = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER


def connect(url: str, source_system: int, source_component: int) -> mavutil.mavfile:
    """A pymavlink connection ("udpin:127.0.0.1:14540", "/dev/ttyAMA0,921600", ...) speaking
    MAVLink 2."""
    if "," in url and not url.startswith(("udp", "tcp")):
        device, baud = url.rsplit(",", 1)
        conn = mavutil.mavlink_connection(
            device, baud=int(baud), source_system=source_system, source_component=source_component
        )
    else:
        conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component)
    return conn


def local_port(conn: mavutil.mavfile) -> int:
    """The UDP port a connection is bound to."""
    return int(conn.port.getsockname()[1])
