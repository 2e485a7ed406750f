"""The ``khepera`` command: parses options and calls library functions, nothing more."""

from __future__ import annotations

import typer

from khepera_cli import (
    animate_cmd,
    architectures_cmd,
    calibrate_cmd,
    doctor_cmd,
    download_cmd,
    evolve_cmd,
    mock_cmd,
    replicate_cmd,
    sheet_cmd,
    simulate_cmd,
    tables_cmd,
)
from khepera_cli import demo as demo_cmd
from khepera_cli import info as info_cmd

app = typer.Typer(
    name="khepera",
    help="Hardware-in-the-loop evolutionary robotics on the Khepera and its Gripper turret.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

app.command("info")(info_cmd.info_command)
app.command("doctor")(doctor_cmd.doctor_command)
app.add_typer(mock_cmd.app, name="mock")
tables_cmd.app.add_typer(calibrate_cmd.compare_app)
app.add_typer(tables_cmd.app, name="tables", help="Inspect, plot, compare, import and export calibration tables.")
app.add_typer(calibrate_cmd.app, name="calibrate", help="Measure IR sweeps and the motor grid on a robot.")
app.command("simulate")(simulate_cmd.simulate_command)
app.command("evolve")(evolve_cmd.evolve_command)
app.command("report")(evolve_cmd.report_command)
app.command("download")(download_cmd.download_command)
app.command("compare")(download_cmd.compare_command)
app.command("placement-sheet")(sheet_cmd.placement_sheet_command)
app.command("animate")(animate_cmd.animate_command)
app.command("replicate")(replicate_cmd.replicate_command)
app.command("architectures")(architectures_cmd.architectures_command)
app.command("demo")(demo_cmd.demo_command)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
