"""`wrench-act-fake-ur`: serve a twin UR5e as a UR e-Series controller on a loopback address.

The unmodified `ur_rtde` wheel connects to it as to a real robot (RTDE 30004, dashboard 29999, script 30003),
so the real-hardware drivers of wrench_act can be rehearsed with contact physics and an F/T sensor. Two fakes
run side by side on two addresses: `127.0.0.1` (follower) and `127.0.0.2` (leader, with `--follower_host
127.0.0.1`: a scripted person pushes its Axia80 handle, served as a Net F/T on port 49152). Stop with Ctrl-C.
"""

import logging
import signal
import threading
from dataclasses import dataclass

from wrench_act.fake_ur.handle import HandGrip, HandleModel
from wrench_act.fake_ur.server import FakeUR, FakeURConfig
from wrench_act.scripts.cli_args import flag, loopback_host, non_negative, one_of, parse_config, positive
from wrench_act.sim.config_twin import TwinConfig
from wrench_act.sim.tasks import TASKS


@dataclass
class FakeURCommand:
    """The flags of `wrench-act-fake-ur`."""

    # Loopback address to serve on (127.x.x.x).
    host: str = flag("127.0.0.1", check=loopback_host)
    role: str = flag("follower", check=one_of(("follower", "leader")))
    task: str = flag("peg_insertion", check=one_of(sorted(TASKS)))
    # Leader only: the follower fake whose scene the scripted person at the handle watches.
    follower_host: str | None = flag(None, check=loopback_host)
    # Leader only: "scripted" (a person follows the task's script at the handle; needs --follower_host) or "idle"
    # (the enabling input held, nobody touching the handle).
    person: str = flag("scripted", check=one_of(("scripted", "idle")))
    # Leader only: the handle's mass on its Axia80 (kg); its weight loads the sensor as on the real pair.
    handle_mass_kg: float = flag(0.4, check=non_negative)
    # Leader only: how a hand grips the handle (the scripted person's, `fake grip`'s): stiffness (N/m), damping (N s/m).
    grip_stiffness_n_m: float = flag(1000.0, check=positive)
    grip_damping_ns_m: float = flag(10.0, check=non_negative)
    # Leader only: the HTTP port of the handle Net F/T's web server (calibration, RDT rate, filter); 80 as on the
    # real sensor, which needs root: elsewhere pass another and the same --teleop.leader.sensor_http_port.
    netft_http_port: int = flag(80, check=positive)
    # Seed of the first episode's scene.
    seed: int = flag(0, check=non_negative)
    # Camera images (pixels).
    camera_height: int = flag(240, check=positive)
    camera_width: int = flag(320, check=positive)
    # Do not serve: send one dashboard command (e.g. 'fake protective_stop') to --host and print the reply.
    send: str | None = None
    log_level: str = flag("INFO", check=one_of(("DEBUG", "INFO", "WARNING", "ERROR")))


def parse_args(argv: list[str] | None) -> FakeURCommand:
    return parse_config(FakeURCommand, argv, "wrench-act-fake-ur")


def send(host: str, command: str, timeout_s: float = 2.5) -> str:
    """One dashboard command to the controller on `host` (port 29999); its one-line reply."""
    import socket

    with socket.create_connection((host, 29999), timeout=timeout_s) as sock:
        stream = sock.makefile("rw", newline="\n")
        stream.readline()  # banner
        stream.write(command + "\n")
        stream.flush()
        return stream.readline().strip()


def main(argv: list[str] | None = None) -> None:
    a = parse_args(argv)
    if a.send is not None:
        try:
            print(send(a.host, a.send))
        except OSError as exc:
            raise SystemExit(f"wrench-act-fake-ur: no dashboard on {a.host}:29999 ({exc})") from None
        return
    logging.basicConfig(level=a.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    twin = TwinConfig(task=a.task, seed=a.seed, image_height=a.camera_height, image_width=a.camera_width)
    try:
        config = FakeURConfig(
            host=a.host,
            role=a.role,
            twin=twin,
            follower_host=a.follower_host,
            person=a.person,
            handle=HandleModel(mass_kg=a.handle_mass_kg),
            grip=HandGrip(stiffness_n_m=a.grip_stiffness_n_m, damping_ns_m=a.grip_damping_ns_m),
            netft_http_port=a.netft_http_port,
        )
    except ValueError as exc:
        raise SystemExit(f"wrench-act-fake-ur: {exc}") from None
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    try:
        fake = FakeUR(config).start()
    except (OSError, RuntimeError) as exc:
        raise SystemExit(f"wrench-act-fake-ur: cannot serve on {a.host}: {exc}") from None
    print(f"wrench-act-fake-ur: {a.role} on {a.host} ready (task {a.task})", flush=True)
    try:
        done.wait()
    finally:
        fake.close()


if __name__ == "__main__":
    main()
