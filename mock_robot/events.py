"""Event vocabulary of the mock robot (docs/architecture.md, "Event vocabulary").

The simulator and the harness define the same names themselves; a test checks they are equal.
Every event recorded by :class:`mock_robot.physics.RobotModel` is a dict with at least
``"t"`` (robot seconds), ``"kind"`` (one of :data:`EVENT_KINDS`) and ``"index"`` (its position
in the event list), plus the robot pose (``x``, ``y``, ``heading``) and, where relevant, the
object position (``obj_x``, ``obj_y``).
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

#: The shared event vocabulary, in the order of docs/architecture.md.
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

__all__ = [
    "EVENT_KINDS",
    "PICKUP_ATTEMPT",
    "PICKUP_SUCCESS",
    "PICKUP_NOTHING",
    "WALL_GRASP",
    "RELEASE_OUTSIDE",
    "RELEASE_INSIDE",
    "WALL_CONTACT",
    "TARGET_DISPLACED",
]
