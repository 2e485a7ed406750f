"""``khepera demo`` (what ``make demo`` runs): the pipeline so far, end to end on the mock robot.

Today: start the mock robot on a pty (as ``khepera mock serve``), connect to it through that port like
any serial port, print the version and gripper status, then drive a short square in position mode while
a live table shows the 8 proximity sensors, and stop.
"""

from __future__ import annotations

from typing import Annotated

import typer
from rich.live import Live
from rich.table import Table

from khepera_cli.common import cli_errors, console, open_robot
from khepera_cli.info import sensor_table
from khepera_cli.mockproc import MockProcess


def demo(
    side_mm: Annotated[float, typer.Option("--side", help="Side of the square, mm.")] = 100.0,
    seed: Annotated[int, typer.Option(help="Seed of the mock robot.")] = 0,
) -> None:
    """Run the demo on a mock robot served on a pty."""
    from khepera_hw.motion import drive_square
    from mock_robot.supervisor import connect as connect_supervisor

    with cli_errors():
        console.rule("khepera-hil demo: the mock robot on a pty")
        with MockProcess(["--seed", str(seed)]) as server:
            console.print(f"mock robot serving on [bold]{server.port}[/bold] (supervisor {server.supervisor_path})")
            sup = connect_supervisor(server.port)
            world = sup.world()
            arena = world["arena"]
            # start beside the lower wall, heading along it, so the right-hand sensors see it on the first side
            sup.place_robot(arena["width"] / 2 - side_mm / 2, 40.0, 0.0)
            with open_robot(server.port) as robot:
                version = robot.version()
                console.print(f"robot: BIOS {version.bios}, protocol {version.protocol}")
                if robot.gripper is None:
                    console.print("gripper: not present")
                else:
                    gv = robot.gripper.version()
                    console.print(
                        f"gripper: turret 1 version {gv[0]}.{gv[1]}, arm at {robot.gripper.read_arm_position()}, "
                        f"barrier {robot.gripper.read_barrier()}"
                    )
                with Live(sensor_table(robot.read_proximity()), console=console, refresh_per_second=10) as live:

                    def show(leg: int, enc: tuple[int, int]) -> None:
                        live.update(_panel(robot.read_proximity(), leg, enc))

                    drive_square(robot, side_mm, on_poll=show)
                console.print()
                pose = sup.pose()
                console.print(
                    f"square done, motors stopped. True pose: x={pose['x']:.1f} mm, y={pose['y']:.1f} mm, "
                    f"heading={pose['heading']:.1f} deg (the encoders and the true pose drift apart, as on a real robot)"
                )
            sup.close()


def _panel(prox, leg: int, enc) -> Table:
    table = sensor_table(prox, title=f"square, leg {leg + 1}/8 - encoders {enc[0]}, {enc[1]}")
    return table
