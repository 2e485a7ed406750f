"""Wall contacts from stalled wheels (the encoder rule), and the judge's agreement with the truth per event kind."""

from __future__ import annotations

import pytest

from harness.judge import (
    CONTACT_WINDOW_STEPS,
    JUDGED_KINDS,
    EventRecord,
    JudgeRules,
    ProcedureRecord,
    SensorJudge,
    judge_agreement,
)

WALL = [300, 700, 1023, 1023, 650, 250, 0, 0]
SPAN = 0.1  # one cycle: a wheel at 10 units should make 100 pulses


def kinds(events):
    return [e.kind for e in events]


def test_wheel_motion_compares_the_wheels_common_progress_with_its_share():
    r = JudgeRules(contact_speed=2.0, contact_progress=0.5)
    assert r.wheel_motion((100, 100), (95, 97), SPAN) is False  # moving freely
    assert r.wheel_motion((100, 100), (10, 12), SPAN) is True  # both stalled
    assert r.wheel_motion((-100, -100), (-10, -12), SPAN) is True  # backing into a wall
    assert r.wheel_motion((-100, -100), (-60, -70), SPAN) is False
    # pinned at a wall while turning: the turn goes on (one wheel even counts the other way), the body does not
    assert r.wheel_motion((20, -100), (56, -64), SPAN) is True
    assert r.wheel_motion((0, 100), (-45, 55), SPAN) is True  # a pivot on one wheel into a wall
    assert r.wheel_motion((-100, 100), (-90, 95), SPAN) is None  # a turn in place: no motion to expect
    assert r.wheel_motion((10, 20), (0, 0), SPAN) is None  # 1.5 units: below contact_speed
    assert r.wheel_motion((100, 100), (0, 0), 0.0) is None
    # right after a D the wheels are still taking up the speed: a short interval is not judged
    assert r.wheel_motion((30, 30), (0, 0), 0.03) is None
    assert JudgeRules(contact_min_s=0.0).wheel_motion((30, 30), (0, 0), 0.03) is True
    # the speed is the mean over the interval: 100 pulses in 0.5 s is 2 units
    assert r.wheel_motion((100, 100), (0, 0), 0.5) is True
    assert r.wheel_motion((100, 100), (0, 0), 0.6) is None


def test_an_encoder_contact_starts_after_consecutive_stalls_and_ends_when_the_wheels_move():
    j = SensorJudge(JudgeRules(contact_readings=2))
    j.start_epoch(0)
    stalled, free, idle = ((100, 100), (5, 5)), ((100, 100), (98, 99)), ((0, 0), (0, 0))
    seq = [free, stalled, free, stalled, stalled, stalled, idle, stalled, free, stalled, stalled]
    out = [kinds(j.on_encoders(i, want, made, SPAN)) for i, (want, made) in enumerate(seq)]
    # one stalled reading is not a contact; two are; standing still changes nothing; moving freely ends it
    assert out == [[], [], [], [], ["wall_contact"], [], [], [], [], [], ["wall_contact"]]
    j.start_epoch(1)  # a new epoch starts out of contact and with no stalls counted
    assert kinds(j.on_encoders(0, *stalled, SPAN)) == []


def test_the_encoder_judge_ignores_bright_sensors_and_the_ir_judge_ignores_encoders():
    enc = SensorJudge()
    enc.start_epoch(0)
    assert all(enc.on_reading(i, WALL, 3) == [] for i in range(5))
    ir = SensorJudge(JudgeRules(contact_source="ir"))
    ir.start_epoch(0)
    assert all(ir.on_encoders(i, (100, 100), (0, 0), SPAN) == [] for i in range(5))
    assert kinds(ir.on_reading(5, WALL, 3)) == ["wall_contact"]


def _proc(pid, kind, end=10):
    return ProcedureRecord(id=pid, kind=kind, epoch=0, start_step=0, end_step=end)


def test_agreement_matches_procedure_events_by_procedure_and_contacts_by_time():
    procs = [_proc(0, "pickup"), _proc(1, "pickup"), _proc(2, "release"), _proc(3, "pickup", end=None)]
    judge = [
        EventRecord("pickup_attempt", 0, 1, 0),
        EventRecord("pickup_success", 0, 21, 0),
        EventRecord("pickup_attempt", 0, 30, 1),
        EventRecord("pickup_nothing", 0, 51, 1),
        EventRecord("release_inside", 0, 60, 2),  # the truth says outside
        EventRecord("pickup_attempt", 0, 495, 3),  # cut by the epoch's end: left out
        EventRecord("wall_contact", 0, 100),
        EventRecord("wall_contact", 0, 300),  # nothing near it in the truth
    ]
    truth = [
        EventRecord("pickup_attempt", 0, 8, 0),
        EventRecord("pickup_success", 0, 21, 0),
        EventRecord("pickup_attempt", 0, 37, 1),
        EventRecord("pickup_nothing", 0, 51, 1),
        EventRecord("wall_grasp", 0, 37, 1),  # the judge missed it
        EventRecord("release_outside", 0, 68, 2),
        EventRecord("wall_contact", 0, 100 - CONTACT_WINDOW_STEPS),  # the judge is late, within the window
        EventRecord("wall_contact", 1, 100),  # another epoch: no match
    ]
    a = judge_agreement(judge, truth, procs)
    assert set(a) == set(JUDGED_KINDS)
    assert a["pickup_attempt"] == {"judge": 2, "truth": 2, "matched": 2, "agreement": 1.0}
    assert a["pickup_success"]["agreement"] == a["pickup_nothing"]["agreement"] == 1.0
    assert a["wall_grasp"] == {"judge": 0, "truth": 1, "matched": 0, "agreement": 0.0}
    assert a["release_inside"]["agreement"] == a["release_outside"]["agreement"] == 0.0
    assert a["wall_contact"] == {"judge": 2, "truth": 2, "matched": 1, "agreement": pytest.approx(1 / 3, abs=1e-4)}


def test_agreement_of_a_kind_nobody_counted_is_none_and_a_late_contact_beyond_the_window_misses():
    late = [EventRecord("wall_contact", 0, 50 + CONTACT_WINDOW_STEPS + 1)]
    a = judge_agreement(late, [EventRecord("wall_contact", 0, 50)], [])
    assert a["wall_contact"]["matched"] == 0 and a["wall_contact"]["agreement"] == 0.0
    assert a["release_outside"] == {"judge": 0, "truth": 0, "matched": 0, "agreement": None}
    wide = judge_agreement(late, [EventRecord("wall_contact", 0, 50)], [], window_steps=20)
    assert wide["wall_contact"]["agreement"] == 1.0


def test_a_pickup_whose_arm_rests_on_a_wall_is_a_wall_grasp_at_once_whatever_the_sensors_say():
    j = SensorJudge()
    j.start_epoch(0)
    quiet = [5, 3, 8, 6, 2, 4, 1, 1]
    j.on_pickup_start(0, 10, quiet)  # nothing lit: the sensors alone would never call it a wall grasp
    assert kinds(j.on_arm(0, 18, JudgeRules().arm_rest - 10)) == ["wall_grasp"]
    j.on_pickup_end(0, 29)
    assert kinds(j.on_reading(30, quiet, 3)) == ["pickup_nothing"]  # not counted a second time
    j.on_pickup_start(1, 40, WALL)  # a wall in view, but the arm reached the floor: not a wall grasp
    assert j.on_arm(1, 48, 228) == []
    j.on_pickup_end(1, 59)
    assert kinds(j.on_reading(60, quiet, 3)) == ["pickup_nothing"]
    j.on_pickup_start(2, 70, WALL)  # no arm reading (it failed): the sensors' estimate
    j.on_pickup_end(2, 89)
    assert kinds(j.on_reading(90, quiet, 3)) == ["wall_grasp", "pickup_nothing"]


@pytest.mark.parametrize(
    "ir, arm, touching, outcome",
    [
        ([0, 0, 300, 280, 0, 0, 0, 0], 208, False, "release_outside"),  # a wall ahead, the arm on it
        ([0, 0, 300, 280, 0, 0, 0, 0], 228, False, "release_inside"),  # the arm reached the floor
        ([0, 0, 700, 2, 0, 0, 0, 0], 208, False, "release_outside"),  # a wall close at a slant
        ([0, 0, 500, 2, 0, 0, 0, 0], 208, False, "release_inside"),
        ([0, 0, 5, 5, 0, 0, 0, 0], 208, True, "release_outside"),  # touching it (the wheels stalled)
        ([0, 0, 300, 280, 0, 0, 0, 0], None, False, "release_outside"),  # no arm reading: the sensors alone
        ([0, 0, 700, 2, 0, 0, 0, 0], None, False, "release_inside"),
    ],
)
def test_a_release_is_outside_when_the_arm_rests_on_the_wall_the_head_is_past(ir, arm, touching, outcome):
    j = SensorJudge(JudgeRules(release_rule="trigger"))  # the rule at the trigger (also the epoch end's fallback)
    j.start_epoch(0)
    if touching:
        j.on_encoders(5, (100, 100), (5, 5), SPAN)
    j.on_release_start(0, 10, ir)
    if arm is not None:
        assert j.on_arm(0, 17, arm) == []  # a release's arm is no wall grasp
    assert kinds(j.on_release_drop(0, 17)) == [outcome]
