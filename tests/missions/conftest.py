"""Fixtures of the mission tests: MAVSDK's mission importer talking to a stand-in vehicle."""

from __future__ import annotations

import threading
import time

import pytest

from tests.helpers import free_udp_port


@pytest.fixture(scope="module")
def mavsdk_mission():
    """MAVSDK's MissionRaw plugin, talking to a pymavlink heartbeat that poses as a PX4 quadrotor."""
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.mission_raw import MissionRaw
    from pymavlink import mavutil

    port = free_udp_port()
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    assert sdk.add_any_connection(f"udpin://127.0.0.1:{port}") == mavsdk.ConnectionResult.SUCCESS
    stop = threading.Event()

    def heartbeat():
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
        while not stop.is_set():
            conn.mav.heartbeat_send(
                mavutil.mavlink.MAV_TYPE_QUADROTOR, mavutil.mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0
            )
            time.sleep(0.1)
        conn.close()

    thread = threading.Thread(target=heartbeat, daemon=True)
    thread.start()
    system = sdk.first_autopilot(10.0)
    assert system is not None, "MAVSDK saw no vehicle on the loopback"
    yield MissionRaw(system)
    stop.set()
    thread.join(2)
