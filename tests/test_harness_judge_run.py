"""The download harness's wall-contact judge (stalled wheels), arm readings and link delay, on mock://."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.cycle import DownloadConfig, DownloadRun, robot_side_time
from harness.cyclelog import CycleLog, read_cycle_log
from harness.errors import HarnessError
from harness.genome import HarnessGenome
from harness.judge import JudgeRules
from harness.placement import SupervisorPlacer, find_supervisor
from khepera_hw import Khepera, SerialSettings
from simulator.controller import random_weights
from simulator.world import World

WORLD = World.paper()
L08 = math.log(0.8 / 0.2)
#: both wheel outputs at 0.8 whatever the sensors say (a forward speed), never a pick-up or a release
FORWARD = np.array([0.0] * 20 + [L08, L08, -20, -20])
DRIVER = 22  # random_weights(1, 22): drives about, changing speed often


@pytest.fixture(scope="module")
def tables(default_tables_dir):
    from simulator.tables import load_tables

    return load_tables(default_tables_dir)


class FacingTheWall(SupervisorPlacer):
    """Puts the robot 60 mm from the right-hand wall, facing it, the target far behind."""

    kind = "facing the wall (test)"

    def place_epoch(self, pose, epochs):
        self.supervisor.place_object(60.0, 60.0)
        self.supervisor.place_robot(600.0 - 27.5 - 60.0, 175.0, 0.0)
        return "facing the right-hand wall"


def download(tables, tmp_path, weights, url, *, steps=60, placer=None, rules=None, **config):
    with Khepera.open(url, SerialSettings(baudrate=config.pop("baud", 9600))) as robot:
        sup = find_supervisor(robot)
        run = DownloadRun(
            robot,
            HarnessGenome(weights=np.asarray(weights, dtype=float), path="g", threshold=0.5),
            tables,
            WORLD,
            DownloadConfig(epochs=1, steps=steps, seed=1, rules=rules or JudgeRules(), **config),
            CycleLog(tmp_path / "run.csv"),
            placer=(placer or SupervisorPlacer)(sup),
            supervisor=sup,
        )
        summary = run.run()
    return summary, read_cycle_log(tmp_path / "run.csv")


def test_driving_into_a_wall_is_one_contact_from_the_stalled_wheels_and_the_truth_agrees(tables, tmp_path):
    s, rows = download(tables, tmp_path, FORWARD, "mock://?seed=3", placer=FacingTheWall)
    assert s["status"] == "completed"
    assert s["judge_events"]["wall_contact"] == 1 == s["truth_events"]["wall_contact"]
    assert s["agreement"]["wall_contact"] == {"judge": 1, "truth": 1, "matched": 1, "agreement": 1.0}
    # the counters, zeroed before the epoch (read right after the first D: 0), stop counting at the wall
    # (the mock's wheels stall, with some slip)
    enc = [int(r["enc_left"]) for r in rows if r["enc_left"] != "" and r["phase"] == "control"]
    assert enc[0] == 0 < enc[1] and all(b >= a for a, b in zip(enc, enc[1:], strict=False))
    assert enc[-1] - enc[-11] < 0.2 * 10 * (enc[5] - enc[4])  # the last 10 cycles: under a fifth of free motion
    prepare = next(r for r in rows if r["phase"] == "prepare")
    assert "G,0,0" in prepare["commands"]
    assert s["encoders"]["reads"] == 60 and s["encoders"]["deferred"] == 0


def test_wheels_spinning_at_a_wall_show_no_contact_to_the_encoder_judge_but_do_to_the_ir_judge(tables, tmp_path):
    url = "mock://?seed=3&blocked_slip=1"  # the counters count the commanded motion at the wall
    s, _ = download(tables, tmp_path, FORWARD, url, placer=FacingTheWall)
    assert s["truth_events"]["wall_contact"] == 1 and s["judge_events"]["wall_contact"] == 0
    ir = JudgeRules(contact_source="ir")
    s, _ = download(tables, tmp_path, FORWARD, url, placer=FacingTheWall, rules=ir)
    assert s["judge_events"]["wall_contact"] == 1 and s["encoders"]["contact_source"] == "ir"


def test_no_encoder_reads_needs_the_ir_judge_and_then_sends_no_h(tables, tmp_path):
    with pytest.raises(HarnessError, match="encoder_every 0"):
        DownloadConfig(encoder_every=0)
    s, rows = download(
        tables,
        tmp_path,
        FORWARD,
        "mock://?seed=3",
        placer=FacingTheWall,
        rules=JudgeRules(contact_source="ir"),
        encoder_every=0,
    )
    assert s["encoders"]["reads"] == 0 and not any("H" in r["commands"].split(";") for r in rows)
    assert not any("G,0,0" in r["commands"] for r in rows)


def test_every_kth_cycle_reads_the_encoders(tables, tmp_path):
    s, rows = download(tables, tmp_path, FORWARD, "mock://?seed=3", placer=FacingTheWall, encoder_every=3)
    read = [int(r["step"]) for r in rows if r["phase"] == "control" and r["enc_left"] != ""]
    assert read == list(range(0, 60, 3)) and s["encoders"]["reads"] == 20
    assert s["judge_events"]["wall_contact"] == 1  # the contact is still seen, from the longer intervals


def test_the_link_delay_is_the_g_exchange_and_the_d_command_after_the_n_reply(tables, tmp_path):
    char = 11 / 9600
    s, rows = download(tables, tmp_path, random_weights(1, DRIVER)[0], "mock://?seed=3&line_rate=1&baud=9600")
    assert s["status"] == "completed" and s["timing"]["overruns"] == 0
    with_d = [r for r in rows if r["phase"] == "control" and r["link_delay_s"] != ""]
    assert len(with_d) >= 10 and s["link_delay"]["cycles"] == len(with_d)
    for r in with_d:
        d = next(c for c in r["commands"].split(";") if c.startswith("D,"))
        n_reply = len("n," + ",".join(r[f"s{i}"] for i in range(8))) + 2
        # from the N reply: T,1,G and its reply (6 + 11 characters), then the D command itself reaches the robot
        assert float(r["link_delay_s"]) == pytest.approx((6 + 11 + len(d) + 1) * char, abs=0.0015)
        # from the robot's reading: the N reply's own line time before that
        gap = float(r["sensing_to_action_s"]) - float(r["link_delay_s"])
        assert gap == pytest.approx(n_reply * char, abs=0.0006)
    ld = s["link_delay"]
    assert ld["link_median_s"] <= ld["link_p95_s"] and ld["link_median_s"] < ld["sensing_to_action_median_s"]
    assert "robot_side_time" in ld["estimate"]
    # cycles without a D (speeds unchanged) log no delay
    assert any(r["link_delay_s"] == "" for r in rows if r["phase"] == "control")


def test_at_9600_baud_the_encoder_read_waits_for_a_cycle_with_room_and_no_cycle_overruns(tables, tmp_path):
    s, rows = download(
        tables, tmp_path, random_weights(1, DRIVER)[0], "mock://?seed=3&line_rate=1&baud=9600", steps=100
    )
    enc = s["encoders"]
    assert s["timing"]["overruns"] == 0 and enc["deferred"] > 0 and 0 < enc["reads"] < 100
    for r in rows:
        if r["phase"] == "control":
            assert float(r["work_s"]) <= 0.1  # a read is made only where it fits
    with_h = [r for r in rows if r["phase"] == "control" and r["enc_left"] != ""]
    assert with_h and max(float(r["work_s"]) for r in with_h) <= 0.09 + 0.0001


def test_robot_side_time_splits_the_round_trip_by_bytes():
    assert robot_side_time(1.0, 1.3, 2, 4) == pytest.approx(1.1)
    assert robot_side_time(1.0, 1.0, 9, 3) == 1.0
    assert robot_side_time(2.0, 3.0, 0, 0) == 2.5


def test_read_arm_false_sends_no_arm_reading_and_the_judge_falls_back_to_the_sensors(tables, tmp_path):
    from harness.cycle import pickup_plan, release_plan

    cmds = [c[0] for step in pickup_plan(WORLD, 12, 249, 180) for c in step.commands]
    assert cmds.count("A") == 1 and cmds.index("A") == cmds.index("F") - 1  # read just before closing
    assert "A" not in [c[0] for step in pickup_plan(WORLD, 12, 249, 180, read_arm=False) for c in step.commands]
    assert "A" not in [c[0] for step in release_plan(WORLD, 249, 180, read_arm=False) for c in step.commands]
    picker = random_weights(1, 2)[0]  # fires the pick-up again and again
    s, rows = download(tables, tmp_path, picker, "mock://?seed=3", steps=120)
    assert any("T,1,H,1" in r["commands"] for r in rows) and all(p["arm"] is not None for p in s["procedures"][:-1])
    s, rows = download(tables, tmp_path, picker, "mock://?seed=3", steps=120, rules=JudgeRules(read_arm=False))
    assert not any("T,1,H,1" in r["commands"] for r in rows) and all(p["arm"] is None for p in s["procedures"])
    with pytest.raises(HarnessError, match="read_arm"):
        JudgeRules(read_arm=1)
