"""The mock robot and the simulator agree on which targets a pick-up grips (dynamics, not only geometry).

The pick-up runs on the mock through the driver as the download harness runs it (back off 10 mm, lower the
arm, close, raise), from a grid of target positions in front of the robot; the simulator's
``pickup_outcome`` classifies the same positions. Grid points keep 1 mm or more from the edges of the
grasp window, where the mock's measured back-off (not exactly 10 mm) may tip the result.
"""

from __future__ import annotations

import pytest

from khepera_hw import Khepera
from simulator import kernel
from simulator.sim import world_params
from simulator.world import World

WORLD = World.paper()
P = world_params(WORLD)
R = WORLD.robot.diameter_mm / 2
r = WORLD.target.diameter_mm / 2
G = WORLD.gripper
BACKOFF = WORLD.pickup.backoff_mm
X0, Y0 = 300.0, 175.0

# along the axis: the window of target centres after the back-off is [palm + r, head + tol]
LO, HI = G.palm_x_mm + r, G.head_distance_mm + G.grasp_tolerance_mm
HALF = G.finger_opening_mm / 2 - r
OXS = [LO - 2.0, LO + 1.5, (LO + HI) / 2, HI - 1.5, HI + 2.5]
OYS = [0.0, HALF / 2, HALF - 1.5, HALF + 2.5]


def sim_grips(ox: float, oy: float) -> bool:
    out = kernel.pickup_outcome(X0 - BACKOFF, Y0, 1.0, 0.0, X0 - BACKOFF + ox, Y0 + oy, P)
    return out == kernel.OUT_SUCCESS


def mock_grips(ox: float, oy: float) -> bool:
    with Khepera.open("mock://?seed=3") as robot:
        sup = robot.link.port.supervisor
        clock, g = robot.link.clock, robot.gripper
        sup.place_robot(X0, Y0, 0.0)
        sup.place_object(X0 - BACKOFF + ox, Y0 + oy)
        g.open()
        g.arm_up()
        clock.sleep(1.0)
        speed = robot.units.mm_s_to_speed(BACKOFF / 0.1)
        robot.set_speed(-round(speed), -round(speed))
        clock.sleep(0.1)
        robot.set_speed(0, 0)
        g.arm_down()
        clock.sleep(0.8)
        g.close()
        clock.sleep(0.6)
        g.arm_up()
        clock.sleep(0.8)
        return sup.object_state()["state"] == "gripped"


@pytest.mark.parametrize("oy", OYS)
@pytest.mark.parametrize("ox", OXS)
def test_mock_and_simulator_grip_the_same_targets(ox, oy):
    assert X0 - BACKOFF + ox - r > X0 + R, "grid point inside the body before the back-off"
    assert mock_grips(ox, oy) == sim_grips(ox, oy)


def test_the_grid_holds_grips_and_misses():
    outcomes = {sim_grips(ox, oy) for ox in OXS for oy in OYS}
    assert outcomes == {True, False}
