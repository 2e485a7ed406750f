"""The ``khepera`` command: parses options and calls library functions, nothing more."""

from __future__ import annotations

import typer

from khepera_cli import info as info_cmd
from khepera_cli import mock_cmd
from khepera_cli import demo as demo_cmd

app = typer.Typer(
    name="khepera",
    help="Hardware-in-the-loop evolutionary robotics on the Khepera and its Gripper turret.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

app.command("info")(info_cmd.info)
app.command("demo")(demo_cmd.demo)
app.add_typer(mock_cmd.app, name="mock")

try:  # the tables commands (calibration package)
    from khepera_cli import tables_cmd

    app.add_typer(tables_cmd.app, name="tables", help="Inspect, plot, import and export calibration tables.")
except ImportError:  # pragma: no cover - only while the package is being assembled
    pass


def main() -> None:
    app()


if __name__ == "__main__":
    main()
