"""The driver against the mock robot, over both transports: in-process mock:// and a real pty.

Each test runs twice through the ``robot`` fixture: once on ``mock://`` (virtual clock) and once on the
pty of a ``khepera mock serve`` child process (real time, accelerated). Neither side knows the other's
code: they meet only on the bytes.
"""

from __future__ import annotations

import math

import pytest

from khepera_hw import (
    ConnectionLostError,
    Khepera,
    LinkConfig,
    NotAKheperaError,
    PortNotFoundError,
    SystemClock,
    TurretNotPresentError,
)
from khepera_hw.motion import move_to
from mock_robot.supervisor import connect as connect_supervisor

PTY_SCALE = 5.0  # the session's pty mock runs 5x real time (tests/conftest.py)


@pytest.fixture(params=["mock", "pty"])
def robot(request):
    if request.param == "mock":
        r = Khepera.open("mock://?seed=3")
    else:
        server = request.getfixturevalue("pty_mock")
        r = Khepera.open(server.port, clock=SystemClock(time_scale=PTY_SCALE))
    with r:
        yield r


@pytest.fixture
def sup(robot):
    s = connect_supervisor(robot.link.port if robot.name.startswith("mock://") else robot.name)
    yield s
    close = getattr(s, "close", None)
    if close:
        close()


def wait(robot, seconds: float) -> None:
    robot.link.clock.sleep(seconds)


def test_version_and_gripper_detected(robot):
    v = robot.version()
    assert v.bios == "5.02" and v.protocol == "5.01"
    assert robot.gripper is not None
    gv = robot.gripper.version()
    assert gv.version >= 0 and gv.revision >= 0


def test_speed_mode_and_stop(robot, sup):
    sup.place_robot(300, 175, 0)
    robot.set_speed(5, 5)
    wait(robot, 0.5)
    assert robot.read_speed() == (5, 5)
    robot.stop()
    wait(robot, 0.3)
    assert robot.read_speed() == (0, 0)
    pose = sup.pose()
    assert pose["x"] > 300 + 5  # it drove forward along +x
    assert abs(pose["y"] - 175) < 10


def test_encoders_set_and_read(robot):
    robot.stop()
    robot.set_encoders(1234, -4321)
    assert robot.read_encoders() == (1234, -4321)
    robot.set_encoders(0, 0)
    assert robot.read_encoders() == (0, 0)


def test_position_mode_reaches_absolute_targets(robot, sup):
    sup.place_robot(300, 175, 0)
    robot.set_encoders(0, 0)
    robot.set_profile(20, 64, 20, 64)
    enc = move_to(robot, 625, 625, timeout=10)  # 50 mm forward
    assert abs(enc[0] - 625) <= 2 and abs(enc[1] - 625) <= 2
    status = robot.read_status()
    assert status.left.on_target and status.right.on_target
    pose = sup.pose()
    assert 300 + 40 < pose["x"] < 300 + 55  # slip: the body travels a little less than the wheels


def test_proximity_sees_a_wall_ahead(robot, sup):
    sup.place_robot(600 - 27.5 - 10, 175, 0)  # facing the right wall, 10 mm gap
    sup.place_object(100, 100)
    wait(robot, 0.05)
    near = robot.read_proximity()
    assert len(near) == 8 and all(0 <= v <= 1023 for v in near)
    assert near[2] > 500 and near[3] > 500
    sup.place_robot(300, 175, 0)
    wait(robot, 0.05)
    far = robot.read_proximity()
    assert far[2] < 100 and far[3] < 100


def test_ambient_and_small_commands(robot):
    amb = robot.read_ambient()
    assert len(amb) == 8 and all(300 < v < 700 for v in amb)  # dark arena: about 500
    robot.set_led(0, 1)
    robot.set_led(1, 2)
    assert 0 <= robot.read_adc(0) <= 1023
    robot.set_speed_pid(3800, 800, 100)
    robot.set_position_pid(3000, 20, 4000)
    robot.write_bus(7, 10)
    assert 0 <= robot.read_bus(10) <= 255
    robot.set_pwm(0, 0)
    robot.stop()


def test_turret_other_than_gripper_is_not_present(robot):
    with pytest.raises(TurretNotPresentError):
        robot.turret(2, "B")


def test_gripper_pick_up_and_release_outside(robot, sup):
    g = robot.gripper
    world = sup.world()
    head = world["gripper"]["head_distance"]
    # robot in the open, object exactly at the gripper head
    sup.place_robot(300, 175, 90)
    sup.place_object(300, 175 + head)
    g.open()
    g.arm_down()
    wait(robot, 1.5)
    assert g.object_present()
    g.close()
    wait(robot, 1.0)
    assert g.read_resistivity() > 20
    g.arm_up()
    wait(robot, 1.5)
    assert sup.object_state()["state"] == "gripped"
    assert g.object_present()
    # carry it to the top wall: head beyond the wall, then release
    sup.place_robot(300, 350 - 27.5 - 2, 90)
    g.arm_down()
    wait(robot, 1.5)
    g.open()
    wait(robot, 1.0)
    g.arm_up()
    wait(robot, 1.0)
    assert sup.object_state()["state"] == "outside"
    kinds = [e["kind"] for e in sup.events()]
    assert "pickup_success" in kinds and "release_outside" in kinds


def test_exception_inside_the_block_stops_the_motors(request):
    """Leaving the context on an exception sends D,0,0: the robot really stops."""
    server = request.getfixturevalue("pty_mock")
    sup = connect_supervisor(server.port)
    sup.place_robot(300, 175, 0)
    clock = SystemClock(time_scale=PTY_SCALE)
    with pytest.raises(RuntimeError):
        with Khepera.open(server.port, clock=clock) as r:
            r.set_speed(3, 3)
            clock.sleep(0.2)
            raise RuntimeError("controller crashed")
    before = sup.pose()
    clock.sleep(0.5)
    after = sup.pose()
    assert math.hypot(after["x"] - before["x"], after["y"] - before["y"]) < 0.5
    with Khepera.open(server.port, clock=clock) as r:
        assert r.read_speed() == (0, 0)
    sup.close()


def test_no_gripper_robot():
    with Khepera.open("mock://?seed=1&gripper=0") as r:
        assert r.gripper is None
    with pytest.raises(TurretNotPresentError):
        Khepera.open("mock://?seed=1&gripper=0", require_gripper=True)


def test_one_percent_corrupted_bytes_10000_reads_are_all_valid():
    """With 1% of the robot's bytes corrupted, 10,000 N reads give only valid readings."""
    # a reply of ~30 bytes is hit with p ~ 0.26; the default 3 resends would give up about 50 times in
    # 10,000 reads (0.26**4), so a noisy line is run with more resends, as a user would (--retries)
    with Khepera.open("mock://?seed=5&corrupt=0.01", link_config=LinkConfig(retries=10)) as r:
        r.link.port.supervisor.place_robot(600 - 27.5 - 15, 175, 0)  # something to see
        for _ in range(10_000):
            v = r.read_proximity()
            assert len(v) == 8 and all(0 <= x <= 1023 for x in v)
        retries = r.stats.total_retries
    # ~30 bytes per reply at 1%: about a quarter of the replies is hit; most are caught and resent
    assert retries > 1000
    print(f"10,000 N reads with 1% corrupted bytes: {retries} retries")


def test_corrupted_bytes_over_the_pty():
    from khepera_cli.mockproc import MockProcess

    with MockProcess(["--seed", "2", "--time-scale", "20", "--faults", "corrupt=0.01"]) as server:
        with Khepera.open(server.port, clock=SystemClock(time_scale=20), link_config=LinkConfig(retries=10)) as r:
            for _ in range(500):
                v = r.read_proximity()
                assert len(v) == 8 and all(0 <= x <= 1023 for x in v)
            assert r.stats.total_retries > 0


def test_spontaneous_reset_mid_session_is_survived():
    with Khepera.open("mock://?seed=2&reset_after=1.0") as r:
        r.set_encoders(500, 500)
        for _ in range(300):  # 3 s of robot time: spans the reset, whose banner arrives mid-session
            assert len(r.read_proximity()) == 8
            r.link.clock.sleep(0.01)
        assert r.link.clock.monotonic() > 1.0
        assert r.read_encoders() == (0, 0)  # the reset cleared the counters


def test_disconnect_gives_connection_lost_and_exit_does_not_hang():
    with pytest.raises(ConnectionLostError):
        with Khepera.open("mock://?seed=2&disconnect_after=0.5") as r:
            for _ in range(10_000):
                r.read_proximity()


def test_silent_robot_times_out():
    from khepera_hw import KheperaTimeoutError

    with pytest.raises(KheperaTimeoutError):
        with Khepera.open("mock://?seed=2&silence_after=0.5") as r:
            for _ in range(10_000):
                r.read_proximity()


def test_port_that_is_not_a_khepera():
    with pytest.raises(NotAKheperaError):
        Khepera.open("loop://")  # echoes our own commands back: nothing answers B


def test_port_that_does_not_exist():
    with pytest.raises(PortNotFoundError, match="/dev/ttyNOPE"):
        Khepera.open("/dev/ttyNOPE")


def test_spy_url_over_the_pty_logs_the_traffic(pty_mock, tmp_path):
    log = tmp_path / "spy.txt"
    with Khepera.open(f"spy://{pty_mock.port}?file={log}", clock=SystemClock(time_scale=PTY_SCALE)) as r:
        assert len(r.read_proximity()) == 8
    text = log.read_text()  # pyserial's hex dump (its file is flushed lazily: check both directions appear)
    assert " TX " in text and " RX " in text


def test_socket_url_to_a_tcp_bridged_robot():
    """socket://host:port works: a loopback TCP server bridges to an in-process mock robot."""
    import socket
    import threading

    import serial

    import mock_robot  # noqa: F401  (registers mock://)

    robot_port = serial.serial_for_url("mock://?seed=9", timeout=0.01)
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    stop = threading.Event()

    def bridge():
        conn, _ = srv.accept()
        conn.settimeout(0.01)
        with conn:
            while not stop.is_set():
                try:
                    data = conn.recv(4096)
                    if not data:
                        break
                    robot_port.write(data)
                except socket.timeout:
                    pass
                out = robot_port.read(robot_port.in_waiting or 1)
                if out:
                    conn.sendall(out)

    t = threading.Thread(target=bridge, daemon=True)
    t.start()
    try:
        host, port = srv.getsockname()
        with Khepera.open(f"socket://{host}:{port}", link_config=LinkConfig(reply_timeout=1.0)) as r:
            assert r.version().bios == "5.02"
            assert len(r.read_proximity()) == 8
    finally:
        stop.set()
        t.join(5)
        srv.close()
        robot_port.close()


def test_a_port_in_use_is_busy(pty_mock):
    from khepera_hw import PortBusyError

    clock = SystemClock(time_scale=PTY_SCALE)
    with Khepera.open(pty_mock.port, clock=clock):
        with pytest.raises(PortBusyError, match=pty_mock.port):
            Khepera.open(pty_mock.port, clock=clock)
