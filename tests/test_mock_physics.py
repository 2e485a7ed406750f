"""Tests of the mock robot's physical model (mock_robot.physics and helpers)."""

from __future__ import annotations

import math

import pytest

from mock_robot.config import MockConfig, MockPhysicsError
from mock_robot.events import EVENT_KINDS
from mock_robot.physics import RobotModel

R = 27.5  # body radius
TICK = 0.01

# Gripper geometry, derived from the mock's defaults (robot frame, mm) so a geometry change does not break
# the gripper tests: the fingers span [PALM, TIP] with inner faces at +-HALF_OPENING; a palm bar THICK thick
# closes the slot behind PALM; a cylinder grips within TOL of HEAD along x.
_CFG = MockConfig()
HEAD = _CFG.head_distance
PALM = _CFG.head_distance - _CFG.finger_length / 2
TIP = _CFG.head_distance + _CFG.finger_length / 2
HALF_OPENING = _CFG.finger_opening / 2
THICK = _CFG.finger_thickness
TOL = _CFG.grasp_tolerance
R_OBJ = _CFG.object_radius
W_ARENA = _CFG.arena_width


def ideal(**kw) -> MockConfig:
    """No slip, no asymmetry, no noise: the kinematics can be computed by hand."""
    base = dict(slip=0.0, slip_noise=0.0, motor_asymmetry=0.0, ir_noise=0.0, ir_gain_spread=0.0, ir_offset_max=0.0)
    base.update(kw)
    return MockConfig(**base)


def kinds(model: RobotModel, since: int = 0) -> list[str]:
    return [e["kind"] for e in model.events(since)]


def wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


# ----------------------------------------------------------------------------- kinematics
def test_straight_line_matches_hand_computation():
    m = RobotModel(ideal(), seed=1)
    m.place_robot(100.0, 175.0, 0.0)
    m.set_speed(10, 10)
    m.advance(1.0)
    # the speed loop slews 6 pulses/10 ms per tick: 6 + 99 * 10 pulses in 100 ticks
    pulses = 6 + 99 * 10
    assert m.read_encoders() == (pulses, pulses)
    p = m.pose()
    assert p["x"] == pytest.approx(100.0 + pulses * 0.08, abs=1e-9)
    assert p["y"] == pytest.approx(175.0, abs=1e-9)
    assert p["heading"] == pytest.approx(0.0, abs=1e-9)
    assert m.read_speed() == (10, 10)


def test_turn_in_place_rate():
    m = RobotModel(ideal(), seed=1)
    m.place_robot(300.0, 175.0, 30.0)
    m.set_speed(-5, 5)
    m.advance(0.05)  # reach the set speed (one slew step)
    h0 = m.pose()["heading"]
    m.advance(1.0)
    rate = (5 - (-5)) * 0.08 * 100 / 53.0  # rad/s
    assert wrap_deg(m.pose()["heading"] - h0) == pytest.approx(math.degrees(rate), abs=1e-6)
    p = m.pose()
    assert (p["x"], p["y"]) == pytest.approx((300.0, 175.0), abs=1e-9)


def test_arc_radius():
    m = RobotModel(ideal(), seed=0)
    m.place_robot(300.0, 100.0, 0.0)
    m.set_speed(4, 8)
    m.advance(0.02)  # both wheels at their set speeds
    p1 = m.pose()
    h1 = math.radians(p1["heading"])
    # constant speeds: an arc of radius b/2 * (vr + vl) / (vr - vl) = 26.5 * 3 = 79.5 mm
    # around the point 79.5 mm to the robot's left
    cx, cy = p1["x"] - 79.5 * math.sin(h1), p1["y"] + 79.5 * math.cos(h1)
    m.advance(2.0)
    p2 = m.pose()
    assert math.hypot(p2["x"] - cx, p2["y"] - cy) == pytest.approx(79.5, abs=1e-6)
    turned = math.degrees((8 - 4) * 0.08 * 100 / 53.0 * 2.0)
    assert wrap_deg(p2["heading"] - p1["heading"]) == pytest.approx(wrap_deg(turned), abs=1e-6)


def test_speed_clamped_and_slew_limited():
    m = RobotModel(ideal(), seed=0)
    m.set_speed(500, -500)
    speeds = []
    for _ in range(30):
        m.advance(TICK)
        speeds.append(m.read_speed())
    assert speeds[-1] == (127, -127)
    diffs = [abs(b[0] - a[0]) for a, b in zip(speeds, speeds[1:], strict=False)]
    assert max(diffs) <= 6
    assert speeds[0] == (6, -6)
    # a weaker speed PID makes the wheels slower to reach speed
    m2 = RobotModel(ideal(), seed=0)
    m2.set_speed_pid(950, 200, 100)
    m2.set_speed(20, 20)
    m2.advance(TICK)
    assert 0 < m2.read_speed()[0] < 6


def test_encoder_wrap_32_bit():
    m = RobotModel(ideal(), seed=0)
    m.set_encoders(2**31 - 5, -(2**31) + 5)
    m.set_speed(10, -10)
    m.advance(TICK)  # one tick at the slewed speed 6
    assert m.read_encoders() == (-(2**31) + 1, 2**31 - 1)
    m.set_encoders(2**32 + 7, -1)
    assert m.read_encoders()[0] == 7


def test_time_accumulates_into_ticks():
    m = RobotModel(ideal(), seed=0)
    m.set_speed(5, 5)
    for _ in range(9):
        m.advance(0.001)
    assert m.read_encoders() == (0, 0)
    m.advance(0.001)
    assert m.read_encoders() == (5, 5)
    assert m.time == pytest.approx(0.01)
    with pytest.raises(MockPhysicsError, match="dt"):
        m.advance(-1)


# ----------------------------------------------------------------------------- position mode
def _run_position(m: RobotModel, target: int, limit: float = 10.0):
    trace = []
    while m.time < limit:
        m.advance(TICK)
        trace.append((m.time, m.read_encoders()[0], m.read_speed()[0], m.read_status()))
        if m.read_status()[0] == 1:
            break
    return trace


def test_position_mode_follows_default_profile():
    m = RobotModel(ideal(), seed=0)
    m.set_position_target(2000, -2000)
    st = m.read_status()
    assert st[0] == 0 and st[3] == 0  # moving, not on target
    assert st[1] == 0 and st[4] == 0  # kmatlab: 0 = position mode
    assert st[2] == 2000 and st[5] == -2000  # error = target - position
    trace = _run_position(m, 2000)
    t_end = trace[-1][0]
    # default J 20,64: acceleration 64/256 pulse/10 ms per tick, so 0 -> 20 takes 80 ticks over
    # 810 pulses; same to stop; the remaining ~400 pulses at 20 per tick: ~1.8 s in all
    assert 1.7 <= t_end <= 1.9
    assert m.read_encoders() == (2000, -2000)
    assert m.read_status() == (1, 0, 0, 1, 0, 0)
    peak = max(abs(s) for _, _, s, _ in trace)
    assert peak == 20
    speeds = [s for _, _, s, _ in trace]
    assert max(abs(b - a) for a, b in zip(speeds, speeds[1:], strict=False)) <= 1


def test_position_mode_faster_profile_and_kiks_convention():
    m = RobotModel(ideal(k_convention="kiks"), seed=0)
    m.place_object(300.0, 280.0)  # out of the way: 6000 pulses (480 mm) straight along y = 60
    m.place_robot(40.0, 60.0, 0.0)
    m.set_profile(40, 128, 40, 128)
    m.set_position_target(6000, 6000)
    assert m.read_status()[1] == 1  # kiks: 1 = position mode
    trace = _run_position(m, 6000)
    # 0 -> 40 at 0.5 per tick: 80 ticks, 1620 pulses; same to stop; 2760 pulses at 40: ~2.3 s
    # (the default profile would need ~3.8 s)
    assert 2.2 <= trace[-1][0] <= 2.4
    assert m.read_encoders() == (6000, 6000)
    assert max(abs(s) for _, _, s, _ in trace) == 40
    assert m.read_status() == (1, 1, 0, 1, 1, 0)
    m.set_speed(3, 3)
    m.advance(0.05)
    assert m.read_status()[:2] == (1, 0)  # kiks: 0 = speed mode, on target speed


def test_status_speed_mode_kmatlab():
    m = RobotModel(ideal(), seed=0)
    m.set_speed(20, 20)
    st = m.read_status()
    assert st[:3] == (0, 1, 20)
    m.advance(0.1)
    assert m.read_status() == (1, 1, 0, 1, 1, 0)


def test_position_target_is_in_the_counter_frame_and_clamped():
    m = RobotModel(ideal(), seed=0)
    m.place_robot(300.0, 175.0, 0.0)
    m.set_encoders(1000, -500)
    m.set_position_target(1200, -300)  # 200 pulses ahead on both wheels
    _run_position(m, 1200)
    assert m.read_encoders() == (1200, -300)
    assert m.pose()["x"] == pytest.approx(300.0 + 200 * 0.08, abs=1e-6)
    m.set_position_target(2**30, 0)  # RN clamps targets to +-(2^23 - 2)
    assert m.read_status()[2] == 2**23 - 2 - 1200


def test_pwm_roughly_proportional():
    m = RobotModel(ideal(), seed=0)
    m.set_pwm(100, 200)
    m.advance(1.0)
    vl, vr = m.read_speed()
    assert vl == pytest.approx(50, abs=1)
    assert vr == pytest.approx(100, abs=1)
    m.set_pwm(999, -999)
    m.advance(1.0)
    vl, vr = m.read_speed()  # clamped to 255: 255 * 0.5 = 127.5
    assert vl in (127, 128) and vr in (-127, -128)


# ----------------------------------------------------------------------------- walls
def test_wall_blocks_and_the_wheels_mostly_stall():
    m = RobotModel(ideal(), seed=0)
    m.place_robot(100.0, 60.0, -60.0)  # heading down-right into the bottom wall
    m.set_speed(20, 20)
    contact_seen_at = None
    for i in range(300):
        m.advance(TICK)
        p = m.pose()
        assert p["y"] >= R - 1e-6 and p["x"] >= R - 1e-6
        if contact_seen_at is None and "wall_contact" in kinds(m):
            contact_seen_at = i
    assert contact_seen_at is not None
    assert kinds(m).count("wall_contact") == 1
    p = m.pose()
    assert p["y"] == pytest.approx(R, abs=1e-3)
    enc_before = m.read_encoders()
    m.advance(0.5)
    # the body cannot move: the counters take only the blocked_slip share (0.1) of the commanded 20 x 50 pulses
    assert m.read_encoders()[0] == enc_before[0] + 20 * 50 * MockConfig().blocked_slip
    assert m.read_speed() == (2, 2)  # E: what the encoders count, not the set point
    assert m.read_status()[2] == 18  # K: the speed error shows the stall (Pyro's stall test)
    assert m.pose()["y"] == pytest.approx(p["y"], abs=1e-9)
    ev = m.events()[0]
    assert ev["kind"] == "wall_contact" and ev["t"] > 0 and ev["y"] == pytest.approx(R, abs=0.1)
    # backing away and hitting again is a new contact
    m.set_speed(-20, -20)
    m.advance(1.0)
    m.set_speed(20, 20)
    m.advance(2.0)
    assert kinds(m).count("wall_contact") == 2


@pytest.mark.parametrize("blocked_slip", [0.0, 0.35, 1.0])
def test_blocked_slip_sets_what_the_encoders_count_against_a_wall(blocked_slip):
    m = RobotModel(ideal(blocked_slip=blocked_slip), seed=0)
    m.place_robot(600.0 - R, 175.0, 0.0)  # touching the right-hand wall, facing it
    m.set_speed(10, 10)
    m.advance(0.2)
    before = m.read_encoders()
    m.advance(1.0)
    after = m.read_encoders()
    assert m.pose()["x"] == pytest.approx(600.0 - R, abs=1e-9)
    for a, b in zip(before, after, strict=True):
        assert b - a == pytest.approx(1000 * blocked_slip, abs=1)
    # free again (backing off): the counters count the whole motion
    m.set_speed(-10, -10)
    m.advance(0.1)
    start = m.read_encoders()
    m.advance(0.5)
    assert [b - a for a, b in zip(start, m.read_encoders(), strict=True)] == [-500, -500]


def test_turning_in_place_at_a_wall_is_not_a_stall():
    m = RobotModel(ideal(blocked_slip=0.0), seed=0)
    m.place_robot(600.0 - R, 175.0, 0.0)
    m.set_speed(-8, 8)
    m.advance(0.5)
    left, right = m.read_encoders()
    assert left < -300 and right > 300  # the wheels turn the body: nothing stops a turn in place


def test_blocked_slip_is_a_share():
    for bad in (-0.1, 1.5, float("nan"), True):
        with pytest.raises(MockPhysicsError, match="blocked_slip"):
            MockConfig(blocked_slip=bad)


def test_turning_at_a_wall_is_allowed_and_never_penetrates():
    m = RobotModel(ideal(), seed=0)
    m.place_robot(R, 175.0, 180.0)
    m.set_speed(10, 14)
    for _ in range(400):
        m.advance(TICK)
        p = m.pose()
        assert R - 1e-6 <= p["x"] <= 600 - R + 1e-6
        assert R - 1e-6 <= p["y"] <= 350 - R + 1e-6
    assert abs(wrap_deg(m.pose()["heading"] - 180.0)) > 10  # it turned away


def test_random_drive_never_inside_walls():
    import numpy as np

    rng = np.random.default_rng(5)
    m = RobotModel(seed=3)
    for _ in range(60):
        m.set_speed(int(rng.integers(-30, 31)), int(rng.integers(-30, 31)))
        for _ in range(10):
            m.advance(0.05)
            p = m.pose()
            assert R - 1e-6 <= p["x"] <= 600 - R + 1e-6
            assert R - 1e-6 <= p["y"] <= 350 - R + 1e-6
            o = m.object_state()
            if o["state"] == "floor":
                assert math.hypot(o["x"] - p["x"], o["y"] - p["y"]) >= R + 11.5 - 1e-6
                assert 11.5 - 1e-6 <= o["x"] <= 600 - 11.5 + 1e-6


def test_random_commands_keep_the_world_consistent():
    import numpy as np

    rng = np.random.default_rng(11)
    for seed in range(3):
        m = RobotModel(seed=seed)
        m.place_object(300.0 + HEAD + 10.0, 180.0)  # near the grasp point: things happen
        for _ in range(150):
            c = int(rng.integers(0, 6))
            if c == 0:
                m.set_speed(int(rng.integers(-25, 26)), int(rng.integers(-25, 26)))
            elif c == 1:
                m.set_arm(int(rng.choice([180, 249, 230, 255])))
            elif c == 2:
                m.set_fingers(bool(rng.integers(0, 2)))
            elif c == 3:
                m.set_position_target(*(int(v) for v in rng.integers(-3000, 3000, 2)))
            elif c == 4:
                m.set_pwm(*(int(v) for v in rng.integers(-120, 120, 2)))
            m.advance(float(rng.uniform(0.0, 0.3)))
            p, o = m.pose(), m.object_state()
            assert R - 1e-6 <= p["x"] <= 600 - R + 1e-6 and R - 1e-6 <= p["y"] <= 350 - R + 1e-6
            assert o["state"] in ("floor", "gripped", "outside")
            if o["state"] == "floor":
                assert math.hypot(o["x"] - p["x"], o["y"] - p["y"]) >= R + 11.5 - 1e-6
                assert 11.5 - 1e-6 <= o["x"] <= 600 - 11.5 + 1e-6
                assert 11.5 - 1e-6 <= o["y"] <= 350 - 11.5 + 1e-6
            elif o["state"] == "outside":
                assert not (0 <= o["x"] <= 600 and 0 <= o["y"] <= 350)
            assert 0 <= m.read_finger_position() <= 255 and 165 <= m.read_arm_position() <= 249
            assert all(0 <= v <= 1023 for v in m.read_proximity())
        ks = kinds(m)
        assert set(ks) <= set(EVENT_KINDS)
        # every attempt is resolved (or still running at the very end)
        assert ks.count("pickup_attempt") - ks.count("pickup_success") - ks.count("pickup_nothing") in (0, 1)
        ts = [e["t"] for e in m.events()]
        assert ts == sorted(ts)


def test_slip_makes_odometry_drift_from_true_pose():
    def odometry_error(cfg: MockConfig, seed: int) -> float:
        m = RobotModel(cfg, seed=seed)
        m.place_robot(300.0, 175.0, 0.0)
        x, y, h = 300.0, 175.0, 0.0
        last = m.read_encoders()
        for vl, vr in [(10, 10), (5, -5), (8, 12), (-6, -6), (12, 8)] * 4:
            m.set_speed(vl, vr)
            for _ in range(20):
                m.advance(TICK)
                enc = m.read_encoders()
                dl, dr = (enc[0] - last[0]) * 0.08, (enc[1] - last[1]) * 0.08
                last = enc
                dth = (dr - dl) / 53.0
                chord = 0.5 * (dl + dr) * (math.sin(dth / 2) / (dth / 2) if dth else 1.0)
                x += chord * math.cos(h + dth / 2)
                y += chord * math.sin(h + dth / 2)
                h += dth
        p = m.pose()
        return math.hypot(p["x"] - x, p["y"] - y) + abs(wrap_deg(p["heading"] - math.degrees(h)))

    assert odometry_error(ideal(), 0) < 1e-6
    errs = [odometry_error(MockConfig(), s) for s in range(3)]
    assert all(e > 1.0 for e in errs)
    assert len(set(round(e, 6) for e in errs)) == 3  # seeded: different robots differ


# ----------------------------------------------------------------------------- the cylinder
def test_body_pushes_cylinder_and_wall_stops_both():
    m = RobotModel(ideal(), seed=0)
    m.place_robot(300.0, 175.0, 0.0)
    m.place_object(345.0, 175.0)
    m.set_speed(10, 10)
    m.advance(1.0)
    o, p = m.object_state(), m.pose()
    assert o["state"] == "floor" and o["x"] > 345.0
    assert math.hypot(o["x"] - p["x"], o["y"] - p["y"]) == pytest.approx(R + 11.5, abs=1e-6)
    assert kinds(m).count("target_displaced") == 1
    m.advance(5.0)  # cylinder reaches the right wall and jams
    o, p = m.object_state(), m.pose()
    assert o["x"] == pytest.approx(600 - 11.5, abs=1e-6)
    assert p["x"] == pytest.approx(600 - 11.5 - 11.5 - R, abs=1e-3)
    assert kinds(m).count("target_displaced") == 1


# ----------------------------------------------------------------------------- gripper
def _grip_setup(obj_dx: float = HEAD, obj_dy: float = 0.0, seed: int = 0) -> RobotModel:
    m = RobotModel(ideal(), seed=seed)
    m.place_robot(300.0, 175.0, 0.0)
    m.place_object(300.0 + obj_dx, 175.0 + obj_dy)
    return m


@pytest.mark.parametrize("early_s", [0.0, 0.03, 0.1])
def test_closing_as_the_arm_arrives_is_a_recorded_attempt(early_s):
    """A host whose close comes a little before the arm reaches gripping height (jitter) still makes a
    recorded attempt: attempt, then the grip, never a silent grip."""
    m = _grip_setup()
    cfg = m.config
    down_at = cfg.arm_floor - cfg.arm_down_height * (cfg.arm_floor - cfg.arm_up) / cfg.arm_tip_height_up
    reach_s = (down_at - cfg.arm_up) / (cfg.arm_floor - cfg.arm_up) * cfg.arm_travel_time
    m.set_arm(249)
    m.advance(reach_s - early_s)
    m.set_fingers(True)
    m.advance(1.0)
    kinds = [e["kind"] for e in m.events()]
    assert kinds[:2] == ["pickup_attempt", "pickup_success"], kinds
    assert m.object_state()["state"] == "gripped"


def test_closing_with_the_arm_high_is_no_attempt():
    m = _grip_setup()
    m.set_arm(249)
    m.advance(0.1)  # tips still above the cylinder
    m.set_fingers(True)
    m.advance(1.5)
    assert "pickup_attempt" not in [e["kind"] for e in m.events()]


def test_grip_lift_carry_release_inside():
    m = _grip_setup()
    assert m.read_barrier() <= 10  # arm up: the beam is above the cylinder
    m.set_arm(249)
    m.advance(0.2)
    assert 180 < m.read_arm_position() < 249  # the arm takes time
    m.advance(1.0)
    assert m.read_arm_position() == 249
    assert 200 <= m.read_barrier() <= 255
    assert m.read_resistivity() <= 5
    m.set_fingers(True)
    assert kinds(m) == ["pickup_attempt"]
    m.advance(0.1)
    assert "pickup_success" not in kinds(m)  # the fingers take time too
    m.advance(0.6)
    assert kinds(m) == ["pickup_attempt", "pickup_success"]
    fpos = m.read_finger_position()
    assert 20 < fpos < 200  # stopped short on the object
    assert 130 <= m.read_resistivity() <= 170
    assert m.object_state()["state"] == "gripped"
    m.set_arm(180)
    m.advance(1.2)
    assert m.read_arm_position() == 180
    assert 200 <= m.read_barrier() <= 255  # lifted, still between the fingers
    m.set_speed(-10, 10)
    m.advance(1.0)
    m.set_speed(0, 0)
    m.advance(0.1)
    p, o = m.pose(), m.object_state()
    h = math.radians(p["heading"])
    assert (o["x"], o["y"]) == pytest.approx((p["x"] + HEAD * math.cos(h), p["y"] + HEAD * math.sin(h)))
    t_open = m.time
    m.set_fingers(False)
    m.advance(0.6)
    assert kinds(m)[-1] == "release_inside"
    o2 = m.object_state()
    assert o2["state"] == "floor" and (o2["x"], o2["y"]) == pytest.approx((o["x"], o["y"]))
    assert m.read_finger_position() == 0
    assert m.read_resistivity() <= 5
    ev = m.events()[-1]
    assert ev["obj_x"] == pytest.approx(o["x"]) and ev["t"] == pytest.approx(t_open + 0.01)


def test_release_outside_over_the_wall():
    m = _grip_setup()
    m.set_arm(249)
    m.advance(1.2)
    m.set_fingers(True)
    m.advance(0.6)
    m.set_arm(180)
    m.advance(1.2)
    m.set_speed(20, 20)  # drive to the right wall with the object lifted
    m.advance(3.0)
    m.set_speed(0, 0)
    m.advance(0.1)
    assert m.pose()["x"] == pytest.approx(600 - R, abs=1e-3)
    assert "wall_contact" in kinds(m)
    m.set_arm(249)  # the arm comes to rest on top of the wall
    m.advance(1.2)
    assert 195 < m.read_arm_position() < 249
    m.set_fingers(False)
    m.advance(0.6)
    assert kinds(m)[-1] == "release_outside"
    o = m.object_state()
    assert o["state"] == "outside" and o["x"] > 600
    assert m.read_barrier() <= 10
    assert all(v < 1023 for v in m.read_proximity())


def test_lowered_arm_stops_at_the_wall_before_the_body():
    m = RobotModel(ideal(), seed=0)
    m.place_robot(500.0, 175.0, 0.0)
    m.place_object(100.0, 100.0)
    m.set_arm(249)
    m.advance(1.2)
    m.set_speed(20, 20)
    m.advance(3.0)
    # the finger tips (TIP ahead of the centre, beyond the body's R) touch the wall first
    assert TIP > R
    assert m.pose()["x"] == pytest.approx(W_ARENA - TIP, abs=1e-3)
    assert "wall_contact" in kinds(m)


def test_grasp_nothing():
    assert 150.0 > TIP + R_OBJ  # the cylinder is out of the fingers' reach
    m = _grip_setup(obj_dx=150.0)
    m.set_arm(249)
    m.advance(1.2)
    m.set_fingers(True)
    m.advance(0.7)
    assert kinds(m) == ["pickup_attempt", "pickup_nothing"]
    assert m.read_finger_position() == 255  # end stop
    assert m.read_resistivity() <= 5
    assert m.read_barrier() <= 10
    assert m.object_state()["state"] == "floor"


def test_closing_with_arm_up_is_no_attempt():
    m = _grip_setup()
    m.set_fingers(True)
    m.advance(0.7)
    assert kinds(m) == []
    assert m.read_finger_position() == 255


def test_wall_grasp():
    m = RobotModel(ideal(), seed=0)
    m.place_robot(600 - R, 175.0, 0.0)  # touching the right wall, facing it
    m.place_object(100.0, 100.0)
    m.set_arm(249)
    m.advance(1.2)
    assert m.read_arm_position() < 249  # resting on the wall top
    m.set_fingers(True)
    m.advance(0.7)
    assert kinds(m) == ["pickup_attempt", "wall_grasp", "pickup_nothing"]


def test_lowering_onto_the_cylinder_knocks_it():
    m = _grip_setup(obj_dx=HEAD, obj_dy=HALF_OPENING + THICK / 2)  # under the left finger
    before = m.object_state()
    m.set_arm(249)
    m.advance(1.2)
    assert "target_displaced" in kinds(m)
    after = m.object_state()
    assert math.hypot(after["x"] - before["x"], after["y"] - before["y"]) > 10
    assert after["state"] == "floor"


def test_closing_badly_knocks_it():
    ox = TIP + 6.0  # only its back is between the finger tips
    assert HEAD + TOL < ox < TIP + R_OBJ  # in the slot, too far out to grip
    m = _grip_setup(obj_dx=ox, obj_dy=0.0)
    m.set_arm(249)
    m.advance(1.2)
    assert kinds(m) == []
    m.set_fingers(True)
    m.advance(0.7)
    assert kinds(m) == ["pickup_attempt", "target_displaced", "pickup_nothing"]
    assert m.object_state()["x"] > 300.0 + ox + 10


def test_driving_into_cylinder_with_arm_down_then_grip():
    m = _grip_setup(obj_dx=TIP + R_OBJ + 14.5)  # 14.5 mm beyond the finger tips
    m.set_arm(249)
    m.advance(1.2)
    m.set_speed(5, 5)  # the cylinder slides into the slot, the palm pushes
    m.advance(2.0)
    m.set_speed(0, 0)
    m.advance(0.1)
    assert 200 <= m.read_barrier() <= 255
    m.set_fingers(True)
    m.advance(0.7)
    assert kinds(m)[-2:] == ["pickup_attempt", "pickup_success"]


def test_open_during_attempt_reports_nothing():
    assert 150.0 > TIP + R_OBJ  # the cylinder is out of the fingers' reach
    m = _grip_setup(obj_dx=150.0)
    m.set_arm(249)
    m.advance(1.2)
    m.set_fingers(True)
    m.advance(0.1)
    m.set_fingers(False)
    m.advance(0.5)
    assert kinds(m) == ["pickup_attempt", "pickup_nothing"]
    assert m.read_finger_position() == 0


def test_no_gripper():
    m = RobotModel(MockConfig(gripper=False), seed=0)
    assert m.has_gripper is False
    for call in (
        lambda: m.set_arm(200),
        lambda: m.set_fingers(True),
        m.read_barrier,
        m.read_resistivity,
        m.gripper_version,
        m.read_jumpers,
    ):
        with pytest.raises(MockPhysicsError, match="Turret"):
            call()
    assert m.world()["gripper"]["present"] is False


# ----------------------------------------------------------------------------- other channels
def test_ambient_adc_led_bus():
    m = RobotModel(seed=0)
    amb = m.read_ambient()
    assert len(amb) == 8 and all(480 <= v <= 520 for v in amb)
    lit = RobotModel(MockConfig(lights=((300.0, 260.0, 400.0),)), seed=0)
    lit.place_robot(300.0, 175.0, 90.0)  # facing the light
    a = lit.read_ambient()
    assert a[2] < 400 and a[3] < 400 and a[6] > 470  # front sees it, rear does not
    for ch in range(6):
        assert 0 <= m.read_adc(ch) <= 1023
    with pytest.raises(ValueError, match="channel"):
        m.read_adc(6)
    m.set_led(1, 1)
    m.set_led(0, 2)
    assert m.leds == (1, 1)
    m.set_led(0, 2)
    assert m.leds == (0, 1)
    with pytest.raises(MockPhysicsError, match="LED does not exist"):
        m.set_led(2, 1)
    with pytest.raises(MockPhysicsError, match="not possible"):
        m.set_led(0, 3)
    m.write_bus(300, 5)
    assert m.read_bus(5) == 300 & 0xFF
    with pytest.raises(MockPhysicsError, match="address"):
        m.read_bus(64)
    assert m.gripper_version() == (1, 0) and m.read_jumpers() == 0


def test_reset_stops_motors_and_clears_counters():
    m = RobotModel(seed=0)
    m.set_profile(30, 100, 30, 100)
    m.set_speed(10, 10)
    m.advance(0.5)
    pose = m.pose()
    m.reset()
    assert m.read_encoders() == (0, 0) and m.read_speed() == (0, 0)
    m.advance(0.5)
    assert m.pose() == pose
    m.set_position_target(3000, 3000)
    trace = _run_position(m, 3000, limit=m.time + 5)
    assert max(abs(s) for _, _, s, _ in trace) == 20  # default profile again


def test_supervisor_validation_and_world():
    m = RobotModel(seed=0)
    with pytest.raises(MockPhysicsError, match="wall"):
        m.place_robot(10.0, 100.0, 0.0)
    with pytest.raises(MockPhysicsError, match="object"):
        m.place_robot(*[m.object_state()[k] for k in ("x", "y")], 0.0)
    with pytest.raises(MockPhysicsError, match="robot"):
        m.place_object(m.pose()["x"] + 20.0, m.pose()["y"])
    with pytest.raises(MockPhysicsError, match="finite"):
        m.place_robot(float("nan"), 100.0, 0.0)
    with pytest.raises(MockPhysicsError, match="seed"):
        RobotModel(seed=-1)
    with pytest.raises(MockPhysicsError, match="k_convention"):
        MockConfig(k_convention="other")
    # the palm bar (thickness included) must stay clear of the body, as the simulator's world requires
    cfg = MockConfig()
    clear = cfg.head_distance - cfg.robot_radius - cfg.finger_thickness  # longest allowed half-length
    MockConfig(finger_length=2 * clear)
    with pytest.raises(MockPhysicsError, match="palm bar"):
        MockConfig(finger_length=2 * clear + 1.0)
    with pytest.raises(MockPhysicsError, match="ir_samples"):
        RobotModel(ir_samples="/nonexistent/dir")
    w = m.world()
    assert w["arena"] == {"width": 600.0, "height": 350.0, "wall_height": 30.0}
    assert w["object"]["diameter"] == 23.0 and w["robot"]["diameter"] == 55.0
    g = w["gripper"]
    assert g["head_distance"] == HEAD and g["finger_opening"] > 23.0
    assert g["finger_opening"] == 2 * HALF_OPENING and g["finger_thickness"] == THICK
    assert g["grasp_tolerance"] == TOL
    assert (g["palm_x"], g["tip_x"]) == pytest.approx((PALM, TIP))
    assert g["head_distance"] - w["robot"]["radius"] == pytest.approx(HEAD - R)  # the head beyond the body
    assert len(w["robot"]["ir_sensors"]) == 8
    assert m.events() == [] and m.events(5) == []
    with pytest.raises(MockPhysicsError, match="since"):
        m.events(-1)


def test_event_kinds_are_the_vocabulary():
    assert EVENT_KINDS == (
        "pickup_attempt",
        "pickup_success",
        "pickup_nothing",
        "wall_grasp",
        "release_outside",
        "release_inside",
        "wall_contact",
        "target_displaced",
    )


# ----------------------------------------------------------------------------- determinism, speed
def _script(seed: int) -> list:
    m = RobotModel(seed=seed)
    m.place_robot(200.0, 150.0, 20.0)
    m.place_object(300.0, 175.0)
    out = []
    for i, (vl, vr) in enumerate([(10, 12), (-8, 8), (15, 15), (0, 0), (20, -5)]):
        m.set_speed(vl, vr)
        for _ in range(15):
            m.advance(0.02)
            out.append((m.read_proximity(), m.read_ambient(), m.read_encoders(), m.read_adc(i)))
        m.set_arm(249 if i % 2 == 0 else 180)
        m.set_fingers(i % 2 == 0)
        out.append((m.read_barrier(), m.read_resistivity(), m.pose(), m.object_state()))
    out.append(m.events())
    return out


def test_determinism():
    assert _script(7) == _script(7)
    assert _script(7) != _script(8)


def test_advance_skips_idle_time(monkeypatch):
    """Moving, every 10 ms tick is integrated; stopped, an idle hour is skipped without stepping.

    (How fast ``advance`` runs is a benchmark's business, not a test's: benchmarks/driver.py.)"""
    m = RobotModel(seed=0)
    calls = {"n": 0}
    step = m._step

    def counting_step():
        calls["n"] += 1
        step()

    monkeypatch.setattr(m, "_step", counting_step)
    m.set_speed(7, 9)
    m.advance(100.0)  # 10,000 ticks, bouncing on the walls
    assert calls["n"] == 10_000
    m.set_speed(0, 0)
    m.advance(0.5)  # the wheels come to rest
    n = calls["n"]
    pose = m.pose()
    m.advance(3600.0)  # an idle hour
    assert calls["n"] - n < 10  # skipped, not integrated
    assert m.pose() == pose
    m.set_speed(3, 3)
    m.advance(0.1)  # and time goes on from there
    assert calls["n"] - n >= 10


def test_blocked_slip_is_a_mock_url_key():
    from khepera_hw import Khepera

    with Khepera.open("mock://?blocked_slip=0.5") as robot:
        assert robot.link.port.supervisor.world()["config"]["blocked_slip"] == 0.5
    with Khepera.open("mock://") as robot:
        assert robot.link.port.supervisor.world()["config"]["blocked_slip"] == MockConfig().blocked_slip
    from khepera_hw.errors import PortError

    with pytest.raises(PortError, match="blocked_slip"):
        Khepera.open("mock://?blocked_slip=1.5")
