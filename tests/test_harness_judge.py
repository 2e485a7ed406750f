"""The judges (sensors, operator), their rules, the accuracy measure, and the shared event vocabulary."""

from __future__ import annotations

import pytest

from harness.errors import HarnessError
from harness.judge import (
    EVENT_KINDS,
    JudgeRules,
    OperatorJudge,
    ProcedureRecord,
    ScriptedKeys,
    SensorJudge,
    TerminalKeys,
    judge_accuracy,
    make_judge,
)

QUIET = [5, 3, 8, 6, 2, 4, 1, 1]
WALL_AHEAD = [300, 700, 1023, 1023, 650, 250, 0, 0]  # a wall: wide, six front sensors lit
TARGET_AHEAD = [5, 40, 900, 880, 30, 4, 0, 0]  # the small target: two front sensors
OBLIQUE_WALL = [2, 5, 307, 894, 969, 4, 2, 3]  # a wall at 60 degrees (front sensors unequal)
STEEP_WALL = [2, 5, 21, 640, 1010, 480, 2, 3]  # steeper still: s2 reads the floor


def kinds(events):
    return [e.kind for e in events]


def test_event_vocabulary_is_the_mocks_and_the_simulators():
    from mock_robot.events import EVENT_KINDS as MOCK
    from simulator.events import EVENT_KINDS as SIM

    assert EVENT_KINDS == MOCK == SIM


@pytest.mark.parametrize(
    "field, value",
    [
        ("release_front", 2000),
        ("wall_ahead", -1),
        ("barrier_threshold", 1.5),
        ("contact_on", True),
        ("wall_ahead_count", 7),
        ("operator_window_steps", -1),
        ("contact_sensors", (8,)),
        ("contact_sensors", ()),
        ("contact_source", "bumpers"),
        ("contact_speed", 0),
        ("contact_progress", 1.0),
        ("contact_readings", 0),
        ("contact_min_s", -0.1),
    ],
)
def test_rules_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(HarnessError, match=field):
        JudgeRules(**{field: value})


def test_rules_contact_off_must_not_exceed_on():
    with pytest.raises(HarnessError, match="contact_off"):
        JudgeRules(contact_on=500, contact_off=600)


def test_make_judge_names_the_option():
    assert isinstance(make_judge("sensors"), SensorJudge)
    assert isinstance(make_judge("operator"), OperatorJudge)
    with pytest.raises(HarnessError, match="--judge"):
        make_judge("camera")


def test_pickup_outcome_is_read_from_the_barrier_after_the_procedure():
    j = SensorJudge()
    j.start_epoch(0)
    assert kinds(j.on_pickup_start(0, 10, TARGET_AHEAD)) == ["pickup_attempt"]
    assert kinds(j.on_reading(11, None, 240)) == []  # during the procedure: nothing decided
    assert kinds(j.on_pickup_end(0, 29)) == []
    assert kinds(j.on_reading(30, QUIET, 235)) == ["pickup_success"]
    assert kinds(j.on_reading(31, QUIET, 235)) == []  # decided once


def test_a_grasp_that_got_nothing_at_a_wall_is_a_wall_grasp_and_at_a_target_is_not():
    j = SensorJudge()
    j.start_epoch(0)
    j.on_pickup_start(0, 5, WALL_AHEAD)
    j.on_pickup_end(0, 24)
    assert kinds(j.on_reading(25, QUIET, 3)) == ["wall_grasp", "pickup_nothing"]
    j.on_pickup_start(1, 40, TARGET_AHEAD)
    j.on_pickup_end(1, 59)
    assert kinds(j.on_reading(60, QUIET, 3)) == ["pickup_nothing"]


def _release(j, proc, step, trigger, after):
    """One release procedure from its trigger reading to the first reading after it: what the judge says then
    (nothing is said before)."""
    j.on_release_start(proc, step, trigger)
    assert j.on_arm(proc, step + 7, 208) == [] and kinds(j.on_release_drop(proc, step + 7)) == []
    assert kinds(j.on_release_end(proc, step + 18)) == []
    return kinds(j.on_reading(step + 19, after, 2))


def test_a_release_is_judged_from_the_reading_after_it_against_the_triggers():
    j = SensorJudge()
    j.start_epoch(0)
    # at a wall: the cylinder goes over it, and the front sensors read after the release what they read before
    assert _release(j, 0, 10, WALL_AHEAD, [300, 700, 1023, 1020, 640, 250, 0, 0]) == ["release_outside"]
    # in the open: the cylinder stands at the head, in front of the body, where s2 and s3 now see it
    assert _release(j, 1, 40, QUIET, [5, 40, 480, 510, 30, 4, 1, 1]) == ["release_inside"]
    # a steep wall, where the rule at the trigger is wrong, is told by what stays in front
    assert _release(j, 2, 70, STEEP_WALL, STEEP_WALL) == ["release_outside"]
    # a robot still creeping into the wall when the stop arrives reads it brighter after: outside all the same
    creep = ([200, 500, 640, 700, 450, 150, 0, 0], [260, 640, 900, 960, 560, 190, 0, 0])
    assert _release(j, 4, 100, *creep) == ["release_outside"]
    # a procedure cycle (no IR) settles nothing; the epoch ending before a reading falls back on the trigger
    assert _release(j, 3, 480, WALL_AHEAD, None) == []
    assert kinds(j.end_epoch(500, 2)) == ["release_outside"]
    with pytest.raises(HarnessError, match="release_rule"):
        JudgeRules(release_rule="later")
    with pytest.raises(HarnessError, match="release_seen"):
        JudgeRules(release_seen=0)


def test_release_outcome_comes_from_the_sensors_at_the_trigger():
    j = SensorJudge(JudgeRules(release_rule="trigger"))
    j.start_epoch(0)
    j.on_release_start(0, 100, WALL_AHEAD)
    assert kinds(j.on_release_drop(0, 107)) == ["release_outside"]
    j.on_release_start(1, 200, QUIET)
    assert kinds(j.on_release_drop(1, 207)) == ["release_inside"]
    # a wall at a slant with both front sensors seeing it: outside (the head is 32.5 mm beyond the body)
    j.on_release_start(2, 300, OBLIQUE_WALL)
    assert kinds(j.on_release_drop(2, 307)) == ["release_outside"]
    # documented limit: a wall so slanted that one front sensor reads the floor is judged inside
    j.on_release_start(3, 400, STEEP_WALL)
    assert kinds(j.on_release_drop(3, 407)) == ["release_inside"]


def test_ir_wall_contact_is_one_event_per_episode_with_hysteresis():
    j = SensorJudge(JudgeRules(contact_source="ir", contact_on=1000, contact_off=700))
    j.start_epoch(0)
    seq = [
        QUIET,
        [0, 0, 1010, 990, 0, 0, 0, 0],
        [0, 0, 1023, 1023, 0, 0, 0, 0],
        [0, 0, 800, 750, 0, 0, 0, 0],
        [0, 0, 1005, 900, 0, 0, 0, 0],
        QUIET,
        [0, 0, 0, 0, 0, 0, 1023, 0],
    ]
    out = [kinds(j.on_reading(i, ir, 3)) for i, ir in enumerate(seq)]
    assert out == [[], ["wall_contact"], [], [], [], [], ["wall_contact"]]
    j.start_epoch(1)  # a new epoch starts out of contact
    assert kinds(j.on_reading(0, [0, 0, 0, 0, 0, 0, 1023, 0], 3)) == ["wall_contact"]


def test_a_pickup_cut_by_the_epoch_end_is_settled_with_the_last_barrier_reading():
    j = SensorJudge()
    j.start_epoch(0)
    j.on_pickup_start(0, 490, TARGET_AHEAD)
    j.on_pickup_end(0, 499)
    assert kinds(j.end_epoch(500, 230)) == ["pickup_success"]
    j.start_epoch(1)
    j.on_pickup_start(1, 495, TARGET_AHEAD)
    j.on_pickup_end(1, 499)
    assert kinds(j.end_epoch(500, None)) == []  # no reading: no outcome


def test_operator_judge_counts_a_key_pressed_in_the_window_as_outside():
    j = OperatorJudge(JudgeRules(operator_window_steps=5))
    j.start_epoch(0)
    assert kinds(j.on_release_start(0, 10, QUIET)) == []  # the sensors do not decide
    assert kinds(j.on_release_drop(0, 17)) == []
    assert kinds(j.on_keys(18, 1)) == ["release_outside"]
    j.on_release_end(0, 28)
    assert kinds(j.on_keys(29, 1)) == []  # the release was already judged
    assert j.unattributed_keys == 1


def test_operator_judge_without_a_key_judges_inside_when_the_window_closes():
    j = OperatorJudge(JudgeRules(operator_window_steps=3))
    j.start_epoch(0)
    j.on_release_start(0, 10, WALL_AHEAD)
    j.on_release_drop(0, 17)
    j.on_release_end(0, 28)
    assert kinds(j.on_reading(30, QUIET, 2)) == []
    assert kinds(j.on_reading(31, QUIET, 2)) == []
    assert kinds(j.on_reading(32, QUIET, 2)) == ["release_inside"]
    # and a release still open at the end of the epoch is settled as inside
    j.on_release_start(1, 490, QUIET)
    j.on_release_drop(1, 497)
    assert kinds(j.end_epoch(500, 2)) == ["release_inside"]


def test_operator_keys_outside_any_release_are_counted_but_not_events():
    j = OperatorJudge()
    j.start_epoch(0)
    assert j.on_keys(5, 2) == []
    assert j.unattributed_keys == 2


def test_scripted_keys_follow_their_function():
    keys = ScriptedKeys(lambda i: 1 if i in (2, 4) else 0)
    assert [keys.poll() for _ in range(6)] == [0, 0, 1, 0, 1, 0]


def test_terminal_keys_refuse_a_stdin_that_is_not_a_terminal(tmp_path):
    with open(tmp_path / "in.txt", "w+") as f, pytest.raises(HarnessError, match="terminal"):
        TerminalKeys(f)


def test_accuracy_per_procedure_and_per_kind():
    procs = [
        ProcedureRecord(0, "pickup", 0, 0, 19, judged="pickup_success", truth=["pickup_attempt", "pickup_success"]),
        ProcedureRecord(
            1,
            "pickup",
            0,
            40,
            59,
            judged="pickup_nothing",
            judged_wall_grasp=True,
            truth=["pickup_attempt", "wall_grasp", "pickup_nothing"],
        ),
        ProcedureRecord(2, "pickup", 0, 80, 99, judged="pickup_nothing", truth=["pickup_attempt", "pickup_success"]),
        ProcedureRecord(3, "release", 0, 120, 138, judged="release_outside", truth=["release_outside"]),
        ProcedureRecord(4, "release", 0, 200, 218, judged="release_inside", truth=["release_outside"]),
        ProcedureRecord(5, "pickup", 0, 495, None),  # cut by the end of the epoch: left out
    ]
    acc = judge_accuracy(procs, {"release_outside": 1}, {"release_outside": 2})
    assert acc["pickup_outcome"] == {"correct": 2, "total": 3, "share": round(2 / 3, 4)}
    assert acc["wall_grasp"]["correct"] == 3
    assert acc["release_outcome"]["correct"] == 1 and acc["release_outcome"]["total"] == 2
    assert acc["release_outcome"]["judged->truth"] == {
        "release_inside->release_outside": 1,
        "release_outside->release_outside": 1,
    }
    assert acc["counts"]["release_outside"] == {"judge": 1, "truth": 2}
