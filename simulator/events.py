"""The event vocabulary (docs/architecture.md, "Event vocabulary"), shared by name with the mock robot.

The simulator counts events per robot, per step and per epoch in integer arrays whose last axis follows
:data:`EVENT_KINDS`; the ``EV_*`` constants are the column indices. A test checks that the tuple equals
``mock_robot.events.EVENT_KINDS``.

Meaning in the simulator (docs/simulator.md has the rules):

* ``pickup_attempt`` - a pick-up procedure started (the pick-up output crossed the threshold while the
  gripper was empty and no procedure was running). Every attempt ends in exactly one of
  ``pickup_success`` or ``pickup_nothing``.
* ``wall_grasp`` - the lowered gripper's footprint was over (or within the margin of) a wall when the
  fingers closed; the attempt then ends in ``pickup_nothing``.
* ``release_outside`` / ``release_inside`` - the fingers opened while holding, with the gripper head
  beyond a wall (the object leaves the arena and a new target appears) or inside the arena.
* ``wall_contact`` - a move was refused because the body would enter a wall, and the previous step's
  move was not refused (one event per contact episode).
* ``target_displaced`` - the body ran into the target, or the lowered or closing gripper knocked it:
  the target is put at a new random place.
"""

from __future__ import annotations

PICKUP_ATTEMPT = "pickup_attempt"
PICKUP_SUCCESS = "pickup_success"
PICKUP_NOTHING = "pickup_nothing"
WALL_GRASP = "wall_grasp"
RELEASE_OUTSIDE = "release_outside"
RELEASE_INSIDE = "release_inside"
WALL_CONTACT = "wall_contact"
TARGET_DISPLACED = "target_displaced"

#: The shared event vocabulary, in the order of docs/architecture.md (also the column order of event arrays).
EVENT_KINDS: tuple[str, ...] = (
    PICKUP_ATTEMPT,
    PICKUP_SUCCESS,
    PICKUP_NOTHING,
    WALL_GRASP,
    RELEASE_OUTSIDE,
    RELEASE_INSIDE,
    WALL_CONTACT,
    TARGET_DISPLACED,
)

EV_PICKUP_ATTEMPT = 0
EV_PICKUP_SUCCESS = 1
EV_PICKUP_NOTHING = 2
EV_WALL_GRASP = 3
EV_RELEASE_OUTSIDE = 4
EV_RELEASE_INSIDE = 5
EV_WALL_CONTACT = 6
EV_TARGET_DISPLACED = 7
N_EVENTS = len(EVENT_KINDS)

__all__ = [
    "EVENT_KINDS",
    "N_EVENTS",
    "PICKUP_ATTEMPT",
    "PICKUP_SUCCESS",
    "PICKUP_NOTHING",
    "WALL_GRASP",
    "RELEASE_OUTSIDE",
    "RELEASE_INSIDE",
    "WALL_CONTACT",
    "TARGET_DISPLACED",
    "EV_PICKUP_ATTEMPT",
    "EV_PICKUP_SUCCESS",
    "EV_PICKUP_NOTHING",
    "EV_WALL_GRASP",
    "EV_RELEASE_OUTSIDE",
    "EV_RELEASE_INSIDE",
    "EV_WALL_CONTACT",
    "EV_TARGET_DISPLACED",
]
