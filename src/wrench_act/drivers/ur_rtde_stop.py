"""The stop and close steps the follower and leader drivers share (ur_rtde's control and receive interfaces)."""

import logging
from collections.abc import Callable

logger = logging.getLogger(__name__)


def stop_control_script(control, end_motion: Callable[[], object], name: str, receive_connected: bool = True) -> None:
    """End the motion (`end_motion()`, e.g. forceModeStop or servoStop) and ur_rtde's control script, only while
    the link is up (the control interface's, and `receive_connected` for a driver that also watches its receive
    interface): with it gone, ur_rtde would reconnect inside the call and re-upload its script. A call that fails
    is logged; the controller's own watchdog then ends the motion."""
    if control is None or not receive_connected:
        return
    try:
        if not control.isConnected():
            return
        if control.isProgramRunning():
            end_motion()
        control.stopScript()
    except RuntimeError as exc:
        logger.warning("%s: stop sequence incomplete (%s); the controller watchdog ends the motion", name, exc)


def disconnect_interfaces(*interfaces) -> None:
    """Disconnect every open interface; one that is already gone raises nothing."""
    for interface in interfaces:
        if interface is None:
            continue
        try:
            interface.disconnect()
        except RuntimeError:
            pass
