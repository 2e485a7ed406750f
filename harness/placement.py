"""Where each epoch starts, and who puts the robot and the target there.

Start poses follow the simulator's own rule, from the simulator itself: epoch e of a run with seed S
starts where ``Simulator.reset(seed=S, epoch=e)`` puts robot 0 (stream id 0) - a random pose clear of
the walls and a random target clear of the walls, the body and the gripper's reach. So the robot and
``Simulator.evaluate(..., seed=S, stream_ids=[0])`` (the comparison run) meet the same starting
positions.

A target released outside the arena is put back at a new random place (the simulator does the same at
once); :func:`spawn_target_xy` draws it with the simulator's rule from a seeded numpy Generator.

Who places:

* :class:`SupervisorPlacer` - a mock robot (``mock://`` or a pty served by ``khepera mock serve``): the
  supervisor channel does what a person would do;
* :class:`PromptPlacer` - a real robot: the person is told where (arena frame of docs/architecture.md)
  and the command waits for Enter;
* :class:`NoPlacement` - ``--no-placement``: just continue.

In a world without a target (``target.present`` false: the obstacle world) a start pose has no target
(:attr:`StartPose.has_target` false, its target coordinates NaN, as the simulator's state): the supervisor takes
the mock's cylinder off the arena (``remove_object``), a person is asked to keep the arena clear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Optional, Protocol

import numpy as np

from calibration.placement import find_supervisor  # re-exported: one implementation
from harness.errors import HarnessError
from simulator.tables import SimTables
from simulator.world import World

__all__ = [
    "StartPose",
    "start_poses",
    "spawn_target_xy",
    "Placer",
    "SupervisorPlacer",
    "PromptPlacer",
    "NoPlacement",
    "find_supervisor",
    "FRAME_TEXT",
]

FRAME_TEXT = (
    "arena frame: origin at the lower-left inner corner, x along the long side (0..{w:g} mm), "
    "y along the short side (0..{h:g} mm), heading in degrees counter-clockwise from +x"
)


@dataclass(frozen=True)
class StartPose:
    """Where an epoch starts (mm, degrees CCW from +x, arena frame)."""

    epoch: int
    x: float
    y: float
    heading_deg: float
    target_x: float
    target_y: float

    @property
    def has_target(self) -> bool:
        """False in a world without a target (the target's coordinates are NaN)."""
        return math.isfinite(self.target_x) and math.isfinite(self.target_y)

    def as_dict(self) -> dict[str, Any]:
        """For the log and the summary (the target None in a world without one)."""
        return {
            "epoch": self.epoch,
            "x": round(self.x, 2),
            "y": round(self.y, 2),
            "heading_deg": round(self.heading_deg, 2),
            "target_x": round(self.target_x, 2) if self.has_target else None,
            "target_y": round(self.target_y, 2) if self.has_target else None,
        }


def start_poses(tables: SimTables, world: World, seed: int, epochs: int) -> list[StartPose]:
    """The simulator's start poses of epochs 0..epochs-1 for ``seed`` (robot stream id 0)."""
    from simulator.sim import Simulator

    sim = Simulator(tables, world, n_robots=1, stream_ids=[0])
    out = []
    for e in range(epochs):
        sim.reset(seed=seed, epoch=e)
        s = sim.state(0)
        out.append(StartPose(e, s["x"], s["y"], s["heading_deg"] % 360.0, s["target_x"], s["target_y"]))
    return out


def spawn_target_xy(
    world: World, rng: np.random.Generator, pose: Optional[tuple[float, float, float]] = None, tries: int = 1000
) -> tuple[float, float]:
    """A new target position by the simulator's rule (kernel ``spawn_target``), drawn from ``rng``.

    Clear of the walls by ``target.spawn_wall_clearance_mm``; when the robot's ``pose`` (x, y, heading in
    degrees) is known, also clear of its body and of the lowered gripper's reach.
    """
    r = world.target_radius_mm
    lo = r + world.target.spawn_wall_clearance_mm
    w, h = world.arena.width_mm, world.arena.height_mm
    g = world.gripper
    clr = world.target.spawn_robot_clearance_mm
    x = y = lo
    for _ in range(tries):
        x = lo + (w - 2 * lo) * float(rng.random())
        y = lo + (h - 2 * lo) * float(rng.random())
        if pose is None:
            break
        px, py, ph = pose
        if math.hypot(x - px, y - py) < world.robot_radius_mm + r + clr:
            continue
        c, s = math.cos(math.radians(ph)), math.sin(math.radians(ph))
        ox, oy = (x - px) * c + (y - py) * s, -(x - px) * s + (y - py) * c
        reach_x0 = g.palm_x_mm - g.finger_thickness_mm - r - clr
        reach_x1 = g.tip_x_mm + r + clr
        reach_y = 0.5 * g.finger_opening_mm + g.finger_thickness_mm + r + clr
        if reach_x0 <= ox <= reach_x1 and abs(oy) <= reach_y:
            continue
        break
    return x, y


class Placer(Protocol):
    """Puts the robot and the target where an epoch starts, and a released target back."""

    kind: str

    def place_epoch(self, pose: StartPose, epochs: int) -> str:
        """Place for an epoch; returns a one-line description for the log."""
        ...

    def replace_target(self, x: float, y: float) -> str:
        """Put a new target at (x, y) after one was released outside; returns a description."""
        ...


class SupervisorPlacer:
    """Placement on a mock robot through its supervisor (``place_robot``, ``place_object``)."""

    kind = "supervisor"

    def __init__(self, supervisor: Any) -> None:
        self.supervisor = supervisor

    def place_epoch(self, pose: StartPose, epochs: int) -> str:
        sup = self.supervisor
        from mock_robot.supervisor import SupervisorError

        if not pose.has_target:
            try:
                sup.remove_object()
                sup.place_robot(pose.x, pose.y, pose.heading_deg)
            except SupervisorError as exc:
                raise HarnessError(
                    f"epoch {pose.epoch + 1}: the mock supervisor cannot clear the arena and place the robot at "
                    f"({pose.x:.1f}, {pose.y:.1f}): {exc}"
                ) from None
            return (
                f"supervisor took the cylinder off the arena (no target in this world) and placed the robot at "
                f"({pose.x:.1f}, {pose.y:.1f}, {pose.heading_deg:.1f} deg)"
            )

        # the robot cannot be put on the old target, nor the target on the robot: the robot first, else the
        # cylinder off the arena, the robot, then the cylinder
        try:
            sup.place_robot(pose.x, pose.y, pose.heading_deg)
            sup.place_object(pose.target_x, pose.target_y)
        except SupervisorError:
            try:
                sup.remove_object()
                sup.place_robot(pose.x, pose.y, pose.heading_deg)
                sup.place_object(pose.target_x, pose.target_y)
            except SupervisorError as exc:
                raise HarnessError(
                    f"epoch {pose.epoch + 1}: the mock supervisor cannot place the robot at "
                    f"({pose.x:.1f}, {pose.y:.1f}) and the target at ({pose.target_x:.1f}, "
                    f"{pose.target_y:.1f}): {exc}"
                ) from None
        return (
            f"supervisor placed the robot at ({pose.x:.1f}, {pose.y:.1f}, {pose.heading_deg:.1f} deg) and "
            f"the target at ({pose.target_x:.1f}, {pose.target_y:.1f})"
        )

    def replace_target(self, x: float, y: float) -> str:
        from mock_robot.supervisor import SupervisorError

        try:
            self.supervisor.place_object(x, y)
        except SupervisorError as exc:
            return f"supervisor could not put a new target at ({x:.1f}, {y:.1f}): {exc}"
        return f"supervisor put a new target at ({x:.1f}, {y:.1f})"


class PromptPlacer:
    """Placement by a person: print where, wait for Enter.

    Args:
        world: for the arena size in the instructions.
        prompt: shows a line and waits for Enter (default: ``input``); injectable for tests.
        say: prints a line (default: ``print``).
    """

    kind = "operator"

    def __init__(
        self, world: World, prompt: Optional[Callable[[str], Any]] = None, say: Optional[Callable[[str], Any]] = None
    ) -> None:
        self.world = world
        self.prompt = prompt if prompt is not None else input
        self.say = say if say is not None else print

    def place_epoch(self, pose: StartPose, epochs: int) -> str:
        a = self.world.arena
        if not pose.has_target:
            self.say(
                f"Epoch {pose.epoch + 1}/{epochs}: put the robot at x = {pose.x:.0f} mm, y = {pose.y:.0f} mm, "
                f"heading {pose.heading_deg:.0f} deg ({FRAME_TEXT.format(w=a.width_mm, h=a.height_mm)}); "
                "no target: keep the arena clear of objects."
            )
            self.prompt("Press Enter when done ")
            return (
                f"operator asked to place the robot at ({pose.x:.1f}, {pose.y:.1f}, {pose.heading_deg:.1f} deg) "
                "with the arena clear (no target)"
            )
        self.say(
            f"Epoch {pose.epoch + 1}/{epochs}: put the robot at x = {pose.x:.0f} mm, y = {pose.y:.0f} mm, "
            f"heading {pose.heading_deg:.0f} deg, and the target at x = {pose.target_x:.0f} mm, "
            f"y = {pose.target_y:.0f} mm ({FRAME_TEXT.format(w=a.width_mm, h=a.height_mm)}); the gripper "
            "is open with the arm up."
        )
        self.prompt("Press Enter when done ")
        return (
            f"operator asked to place the robot at ({pose.x:.1f}, {pose.y:.1f}, {pose.heading_deg:.1f} deg) "
            f"and the target at ({pose.target_x:.1f}, {pose.target_y:.1f})"
        )

    def replace_target(self, x: float, y: float) -> str:
        self.say(
            f"The target left the arena: put a target at x = {x:.0f} mm, y = {y:.0f} mm (away from the robot; "
            "the motors are stopped)."
        )
        self.prompt("Press Enter when done ")
        return f"operator asked to put a new target at ({x:.1f}, {y:.1f})"


class NoPlacement:
    """``--no-placement``: nobody places anything; the run just continues."""

    kind = "none"

    def place_epoch(self, pose: StartPose, epochs: int) -> str:
        return "no placement (--no-placement): the robot starts where it is"

    def replace_target(self, x: float, y: float) -> str:
        return "no placement (--no-placement): the target is not put back"
