"""The download harness on the in-process mock robot (mock://, virtual clock): loop, procedures, judge
against the mock's ground truth, placement, safety on every exit, faults."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from harness.cycle import DownloadConfig, DownloadRun, NullObserver
from harness.cyclelog import CycleLog, read_cycle_log
from harness.genome import HarnessGenome
from harness.judge import JudgeRules
from harness.placement import (
    NoPlacement,
    PromptPlacer,
    SupervisorPlacer,
    find_supervisor,
    spawn_target_xy,
    start_poses,
)
from khepera_hw import Khepera, LinkConfig
from simulator.controller import decode, forward, random_weights
from simulator.world import World

from harness_support import HandOverPlacer, TruthOperator

WORLD = World.paper()
#: a hand-made carrier (not evolved): both wheel outputs at 0.8, i.e. motor state int(0.8 n) of n, a forward
#: speed on any table of speeds symmetric about 0; never picks up, releases while holding once the two front
#: sensors are lit (x0 + x1 > 1).
L08 = math.log(0.8 / 0.2)
CARRIER = np.array([0, 0, 0, 0, 0] * 3 + [6, 6, 0, 0, 6] + [L08, L08, -20, -12], dtype=float)
PICKER = 2  # random_weights(1, 2): fires the pick-up unit again and again (many attempts)
DRIVER = 22  # random_weights(1, 22): drives about, changing speed often, into walls now and then


@pytest.fixture(scope="module")
def tables(default_tables_dir):
    from simulator.tables import load_tables

    return load_tables(default_tables_dir)


def genome(weights, name="g"):
    return HarnessGenome(weights=np.asarray(weights, dtype=float), path=name, threshold=0.5)


def open_mock(query=""):
    url = "mock://?seed=3" + (f"&{query}" if query else "")
    return Khepera.open(url, link_config=LinkConfig(retries=3, reply_timeout=0.3))


def run(
    tables,
    tmp_path,
    weights,
    *,
    query="",
    epochs=1,
    steps=120,
    seed=1,
    placer="supervisor",
    judge="sensors",
    keys=None,
    observer=None,
    rules=None,
    name="run",
    backoff="encoders",
):
    robot = open_mock(query)
    sup = find_supervisor(robot)
    if placer == "supervisor":
        placer = SupervisorPlacer(sup)
    elif callable(placer):
        placer = placer(sup, robot)
    cfg = DownloadConfig(
        epochs=epochs, steps=steps, seed=seed, judge=judge, rules=rules or JudgeRules(), backoff=backoff
    )
    log = CycleLog(tmp_path / f"{name}.csv")
    r = DownloadRun(
        robot,
        genome(weights),
        tables,
        WORLD,
        cfg,
        log,
        placer=placer,
        supervisor=sup,
        keys=(keys(sup) if callable(keys) else keys),
        observer=observer,
    )
    summary = r.run()
    return robot, sup, r, summary, read_cycle_log(tmp_path / f"{name}.csv")


def cycles(rows):
    return [r for r in rows if int(r["step"]) >= 0 and r["phase"] not in ("prepare", "end", "placement")]


def test_a_run_paces_every_cycle_at_100_ms_on_the_virtual_clock(tables, tmp_path):
    robot, sup, r, s, rows = run(tables, tmp_path, random_weights(1, DRIVER)[0], epochs=2, steps=60)
    robot.close()
    assert s["status"] == "completed" and s["steps_done"] == 120
    cyc = cycles(rows)
    assert len(cyc) == 120
    starts = np.array([float(c["t_s"]) for c in cyc if c["epoch"] == "0"])
    assert np.allclose(np.diff(starts), 0.1, atol=1e-9)
    t = s["timing"]
    assert t["overruns"] == 0 and t["cycle_median_s"] == pytest.approx(0.1)
    assert 0 < t["serial_share_median"] < 0.2


def test_the_network_is_the_simulators_and_the_speeds_its_motor_states(tables, tmp_path):
    w = random_weights(1, DRIVER)[0]
    robot, _, _, _, rows = run(tables, tmp_path, w, steps=80)
    robot.close()
    speeds = tables.motor.speeds_left
    checked = 0
    for row in cycles(rows):
        if row["phase"] != "control":
            continue
        ir = np.array([int(row[f"s{k}"]) for k in range(8)], dtype=float)
        obs = np.append(np.clip(ir / 1023.0, 0, 1), float(row["holding"]))
        y = np.zeros(4)
        forward(w, obs, y)
        assert np.allclose(y, [float(row[c]) for c in ("y_left", "y_right", "y_pickup", "y_release")], atol=1e-5)
        li, ri, _, _ = decode(y, len(speeds), len(speeds), 0.5)
        assert (int(row["left_state"]), int(row["right_state"])) == (li, ri)
        assert (int(row["left_speed"]), int(row["right_speed"])) == (round(speeds[li]), round(speeds[ri]))
        checked += 1
    assert checked > 40


def test_a_control_cycle_sends_at_most_N_G_D_and_H_and_skips_an_unchanged_D(tables, tmp_path):
    robot, _, _, _, rows = run(tables, tmp_path, random_weights(1, DRIVER)[0], steps=80)
    robot.close()
    last = None
    for row in cycles(rows):
        if row["phase"] != "control":
            last = None
            continue
        cmds = row["commands"].split(";")
        # the encoders come last (after the action), every cycle by default
        assert cmds[:2] == ["N", "T,1,G"] and cmds[-1] == "H" and len(cmds) <= 4
        assert row["enc_left"] != "" and row["enc_right"] != ""
        speeds = (row["left_speed"], row["right_speed"])
        if last is not None:
            assert (len(cmds) == 4) == (speeds != last)
            assert (row["link_delay_s"] != "") == (speeds != last)  # a delay where a D follows the N
        last = speeds


def test_start_positions_follow_the_simulators_rule_and_the_supervisor_places_them(tables, tmp_path):
    robot, sup, r, s, rows = run(tables, tmp_path, np.zeros(24), epochs=2, steps=1, seed=5)
    expected = start_poses(tables, WORLD, 5, 2)
    from simulator.sim import Simulator

    sim = Simulator(tables, WORLD)
    sim.reset(seed=5, epoch=1)
    st = sim.state(0)
    assert (expected[1].x, expected[1].y, expected[1].target_x) == (st["x"], st["y"], st["target_x"])
    assert [e["start"] for e in s["per_epoch"]] == [p.as_dict() for p in expected]
    robot.close()
    # a zero network stands still (wheels at state 12 = speed 0), so the robot is where it was put
    robot2 = open_mock()
    sup2 = find_supervisor(robot2)
    SupervisorPlacer(sup2).place_epoch(expected[0], 1)
    pose, obj = sup2.pose(), sup2.object_state()
    assert (pose["x"], pose["y"]) == pytest.approx((expected[0].x, expected[0].y))
    assert pose["heading"] == pytest.approx(expected[0].heading_deg)
    assert (obj["x"], obj["y"]) == pytest.approx((expected[0].target_x, expected[0].target_y))
    robot2.close()


def test_placement_swaps_a_robot_and_a_target_that_stand_on_each_others_new_places():
    from harness.placement import StartPose

    robot = open_mock()
    sup = find_supervisor(robot)
    try:
        sup.place_robot(200.0, 175.0, 0.0)
        sup.place_object(300.0, 175.0)
        # the robot goes where the target is and the target where the robot is: neither order works alone
        swap = StartPose(epoch=1, x=300.0, y=175.0, heading_deg=90.0, target_x=200.0, target_y=175.0)
        note = SupervisorPlacer(sup).place_epoch(swap, 2)
        pose, obj = sup.pose(), sup.object_state()
        assert (pose["x"], pose["y"], obj["x"], obj["y"]) == pytest.approx((300.0, 175.0, 200.0, 175.0))
        assert "placed the robot at (300.0, 175.0" in note
    finally:
        robot.close()


def _net_backoffs(rows):
    """Per pick-up: how far the robot went back along its heading, from the reading that fired it until the
    fingers close (the simulator's pick-up judges the pose there)."""
    out = []
    for i, r in enumerate(rows):
        if r["phase"] == "pickup:backoff" and rows[i - 1]["phase"] != "pickup:backoff":
            a = r  # the cycle that read the sensors and fired the pick-up (its true pose: at the reading)
            b = next((x for x in rows[i:] if x["phase"] == "pickup:close"), None)
            if b is None or not a["true_x"] or not b["true_x"]:
                continue
            h = math.radians(float(a["true_heading"]))
            dx, dy = float(b["true_x"]) - float(a["true_x"]), float(b["true_y"]) - float(a["true_y"])
            out.append(-(dx * math.cos(h) + dy * math.sin(h)))
    return out


def test_the_back_off_is_completed_from_the_wheels_counters_over_a_slow_line(tables, tmp_path):
    w = random_weights(1, PICKER)[0]
    got = {}
    for mode in ("encoders", "speed"):
        robot, sup, r, s, rows = run(
            tables, tmp_path, w, steps=300, query="line_rate=1&baud=38400", backoff=mode, name=mode
        )
        robot.close()
        got[mode] = (_net_backoffs(rows), s["procedure_steps"], [x["commands"] for x in rows])
    backs, steps, commands = got["encoders"]
    assert len(backs) >= 3 and steps["backoff"] == "encoders" and steps["backoff_completed_mm"]["count"] >= 3
    assert any(c.startswith("C,") for cmd in commands for c in cmd.split(";"))
    speed_backs, speed_steps, speed_commands = got["speed"]
    assert not any(c.startswith("C,") for cmd in speed_commands for c in cmd.split(";"))
    assert speed_steps["backoff_completed_mm"]["count"] == 0
    # the motors' acceleration takes mm off the open-loop step; the counters give them back
    backoff = WORLD.pickup.backoff_mm
    assert np.median(speed_backs) < backoff - 1.0
    assert abs(np.median(backs) - backoff) < 1.0


def test_each_cycle_logs_the_supervisors_true_pose(tables, tmp_path):
    robot, sup, r, s, rows = run(tables, tmp_path, random_weights(1, DRIVER)[0], epochs=2, steps=60, seed=5)
    end_pose = sup.pose()
    world = sup.world()
    robot.close()
    cyc = cycles(rows)
    poses = np.array([[float(c["true_x"]), float(c["true_y"]), float(c["true_heading"])] for c in cyc])
    assert poses.shape == (120, 3)
    radius, w, h = world["robot"]["radius"], world["arena"]["width"], world["arena"]["height"]
    assert np.all((poses[:, 0] >= radius - 1) & (poses[:, 0] <= w - radius + 1))
    assert np.all((poses[:, 1] >= radius - 1) & (poses[:, 1] <= h - radius + 1))
    assert np.all((poses[:, 2] >= 0) & (poses[:, 2] < 360))
    # the robot drives: the pose changes from cycle to cycle, and each epoch's first cycle ends within one
    # cycle's travel (at most 12 speed units = 96 mm/s, 9.6 mm) of where the supervisor placed it
    assert np.count_nonzero(np.hypot(*np.diff(poses[:60, :2], axis=0).T) > 0.1) > 30
    for e, start in enumerate(s["per_epoch"]):
        first = poses[60 * e]
        assert math.hypot(first[0] - start["start"]["x"], first[1] - start["start"]["y"]) < 12.0
    # the pose is read after the cycle's commands, before its wait: the last one is within one cycle's travel
    # of where the robot stopped
    assert math.hypot(poses[-1, 0] - end_pose["x"], poses[-1, 1] - end_pose["y"]) < 12.0
    # prepare and end rows carry no pose
    assert all(row["true_x"] == "" for row in rows if row["phase"] in ("prepare", "end"))


def test_same_seed_same_run(tables, tmp_path):
    w = random_weights(1, PICKER)[0]
    runs = []
    for name in ("a", "b"):
        robot, _, _, s, rows = run(tables, tmp_path, w, epochs=2, steps=60, name=name)
        robot.close()
        runs.append(([{k: v for k, v in r.items() if k != "note"} for r in rows], s["judge_events"], s["truth_events"]))
    assert runs[0] == runs[1]


def test_pickups_take_the_simulators_steps_per_phase_and_the_judge_matches_the_truth(tables, tmp_path):
    robot, sup, r, s, rows = run(tables, tmp_path, random_weights(1, PICKER)[0], epochs=2, steps=150)
    robot.close()
    pu = WORLD.pickup
    procs = [p for p in s["procedures"] if p["kind"] == "pickup" and p["end_step"] is not None]
    assert len(procs) >= 10
    for p in procs:
        phases = [
            row["phase"]
            for row in cycles(rows)
            if int(row["epoch"]) == p["epoch"] and p["start_step"] <= int(row["step"]) <= p["end_step"]
        ]
        assert Counter(phases) == {
            "pickup:backoff": pu.backoff_steps,
            "pickup:lower": pu.lower_steps,
            "pickup:close": pu.close_steps,
            "pickup:raise": pu.raise_steps,
        }
    first = next(row for row in cycles(rows) if row["phase"] == "pickup:backoff")
    assert f"D,-{r.backoff_speed},-{r.backoff_speed}" in first["commands"]
    assert r.backoff_speed == round(WORLD.pickup.backoff_mm / 0.1 / 8)
    assert s["judge_events"]["pickup_attempt"] == s["truth_events"]["pickup_attempt"] == len(s["procedures"])
    acc = s["accuracy"]
    assert acc["pickup_outcome"]["correct"] == acc["pickup_outcome"]["total"] == len(procs)


def test_a_release_at_the_wall_drops_the_target_outside_and_a_new_one_is_placed(tables, tmp_path):
    # facing the right wall 120 mm away, target in the gripper: drive, release, the target leaves the arena
    placer = lambda sup, robot: HandOverPlacer(sup, robot, [(450, 175, 0), (300, 175, 90)])  # noqa: E731
    robot, sup, r, s, rows = run(tables, tmp_path, CARRIER, epochs=2, steps=60, placer=placer)
    rel = [p for p in s["procedures"] if p["kind"] == "release"]
    assert len(rel) == 2
    for p in rel:
        assert p["judged"] == p["truth_outcome"] == "release_outside"
        phases = Counter(
            row["phase"]
            for row in cycles(rows)
            if int(row["epoch"]) == p["epoch"] and p["start_step"] <= int(row["step"]) <= p["end_step"]
        )
        re_ = WORLD.release
        assert phases == {
            "release:lower": re_.lower_steps,
            "release:open": re_.open_steps,
            "release:raise": re_.raise_steps,
        }
    assert s["accuracy"]["release_outcome"]["share"] == 1.0
    assert s["judge_events"]["release_outside"] == s["truth_events"]["release_outside"] == 2
    notes = [row["note"] for row in rows if "new target" in row["note"]]
    assert len(notes) == 2  # the supervisor put a target back each time, as the simulator does
    assert sup.object_state()["state"] == "floor"
    robot.close()


def test_the_operator_judge_counts_key_presses_within_the_release(tables, tmp_path):
    placer = lambda sup, robot: HandOverPlacer(sup, robot, (450, 175, 0))  # noqa: E731
    robot, sup, r, s, rows = run(
        tables, tmp_path, CARRIER, steps=60, placer=placer, judge="operator", keys=TruthOperator
    )
    robot.close()
    assert s["judge"] == "operator"
    assert s["judge_events"]["release_outside"] == s["truth_events"]["release_outside"] == 1
    assert any(row["keys"] == "1" for row in rows)
    # nobody at the keyboard: the same release is judged inside
    robot, sup, r, s, rows = run(tables, tmp_path, CARRIER, steps=60, placer=placer, judge="operator", name="nokeys")
    robot.close()
    assert s["judge_events"]["release_inside"] == 1 and s["truth_events"]["release_outside"] == 1
    assert s["accuracy"]["release_outcome"]["correct"] == 0


def test_a_person_is_told_where_to_place_and_the_run_waits_for_enter(tables, tmp_path):
    said, asked = [], []
    placer = lambda sup, robot: PromptPlacer(WORLD, prompt=asked.append, say=said.append)  # noqa: E731
    robot, sup, r, s, rows = run(tables, tmp_path, np.zeros(24), epochs=2, steps=3, placer=placer, seed=4)
    robot.close()
    poses = start_poses(tables, WORLD, 4, 2)
    assert len(asked) == 2 and all("Enter" in a for a in asked)
    assert f"x = {poses[1].x:.0f} mm" in said[1] and f"heading {poses[1].heading_deg:.0f} deg" in said[1]
    assert f"target at x = {poses[1].target_x:.0f} mm" in said[1]
    assert s["placement"] == "operator"


def test_no_placement_just_continues(tables, tmp_path):
    robot, sup, r, s, rows = run(tables, tmp_path, np.zeros(24), epochs=2, steps=3, placer=NoPlacement())
    robot.close()
    assert s["status"] == "completed"
    assert all("no placement" in e["placement"] for e in s["per_epoch"])


def test_spawned_targets_keep_clear_of_walls_body_and_reach():
    rng = np.random.default_rng(0)
    for _ in range(200):
        pose = (float(rng.uniform(40, 560)), float(rng.uniform(40, 310)), float(rng.uniform(0, 360)))
        x, y = spawn_target_xy(WORLD, rng, pose)
        lo = WORLD.target_radius_mm + WORLD.target.spawn_wall_clearance_mm
        assert lo <= x <= 600 - lo and lo <= y <= 350 - lo
        assert math.hypot(x - pose[0], y - pose[1]) >= WORLD.robot_radius_mm + WORLD.target_radius_mm


def _safe_state(sup, robot):
    """Fingers open, arm up and wheels stopped, read on the mock (after the motions finish)."""
    robot.link.clock.sleep(1.2)
    g = robot.gripper
    return robot.read_speed(), g.read_finger_position(), g.read_arm_position()


class _Interrupt(NullObserver):
    def __init__(self, at):
        self.at = at

    def cycle(self, record, run):
        if run.steps_done == self.at:
            raise KeyboardInterrupt


def test_ctrl_c_stops_the_motors_and_leaves_the_gripper_open_with_the_arm_up(tables, tmp_path):
    # interrupt in the middle of a pick-up: arm down, fingers closing
    robot, sup, r, s, rows = run(tables, tmp_path, random_weights(1, PICKER)[0], steps=100, observer=_Interrupt(10))
    assert s["status"] == "interrupted" and s["steps_done"] == 10
    assert s["safety"] == {"motors_stopped": True, "gripper_open": True, "arm_up": True}
    assert _safe_state(sup, robot) == ((0, 0), 0, robot.gripper.settings.arm_up)
    assert len(cycles(rows)) == 10
    robot.close()


def test_the_end_of_the_run_leaves_the_robot_safe_even_while_holding(tables, tmp_path):
    placer = lambda sup, robot: HandOverPlacer(sup, robot, (300, 175, 90))  # noqa: E731
    robot, sup, r, s, rows = run(tables, tmp_path, CARRIER, steps=5, placer=placer)
    assert s["status"] == "completed"
    assert _safe_state(sup, robot) == ((0, 0), 0, robot.gripper.settings.arm_up)
    robot.close()


def test_a_noisy_line_with_1_percent_corrupted_bytes_completes(tables, tmp_path):
    robot, sup, r, s, rows = run(
        tables, tmp_path, random_weights(1, PICKER)[0], query="corrupt=0.01", epochs=2, steps=150
    )
    robot.close()
    assert s["status"] == "completed" and len(cycles(rows)) == 300
    assert s["link"]["retries"]  # the driver resent
    for row in cycles(rows):
        if row["s0"]:
            assert all(0 <= int(row[f"s{k}"]) <= 1023 for k in range(8))
    # commands that gave up were resent at the next cycle: every procedure still ran all its steps
    assert s["judge_events"]["pickup_attempt"] >= 10


def test_a_disconnect_half_way_ends_the_run_with_the_log_intact(tables, tmp_path):
    robot, sup, r, s, rows = run(
        tables, tmp_path, random_weights(1, DRIVER)[0], query="disconnect_after=8", epochs=2, steps=100
    )
    robot.close()
    assert s["status"] == "connection lost"
    assert "lost" in s["message"] and "disconnect" in s["message"]
    cyc = cycles(rows)
    assert 0 < len(cyc) == s["steps_done"] < 200
    assert [int(c["step"]) for c in cyc] == list(range(len(cyc)))  # no gap, nothing half-written
    assert s["safety"] == {"motors_stopped": False, "gripper_open": False, "arm_up": False}  # the line is gone


def test_a_robot_that_stops_answering_ends_the_run_and_says_so(tables, tmp_path):
    robot, sup, r, s, rows = run(
        tables, tmp_path, random_weights(1, DRIVER)[0], query="silence_after=6", epochs=1, steps=200
    )
    robot.close()
    assert s["status"] == "robot stopped answering"
    assert "3 consecutive cycles failed" in s["message"] and "no reply" in s["message"]
    assert s["steps_done"] < 100
    assert s["lost_cycles"] >= 3


def test_the_summary_is_rewritten_after_every_epoch(tables, tmp_path):
    import json

    class Peek(NullObserver):
        def epoch_started(self, epoch, pose, placement):
            if epoch == 1:
                data = json.loads((tmp_path / "run.json").read_text())
                seen.append((data["status"], data["epochs_done"]))

    seen = []
    robot, _, _, s, _ = run(tables, tmp_path, np.zeros(24), epochs=2, steps=3, observer=Peek())
    robot.close()
    assert seen == [("running", 1)]
    assert s["status"] == "completed" and s["epochs_done"] == 2


def test_a_robot_without_a_gripper_is_refused(tables, tmp_path):
    robot = Khepera.open("mock://?seed=1&gripper=0")
    from harness.errors import HarnessError

    with pytest.raises(HarnessError, match="no gripper"):
        DownloadRun(robot, genome(np.zeros(24)), tables, WORLD, DownloadConfig(steps=1), CycleLog(tmp_path / "x.csv"))
    robot.close()
