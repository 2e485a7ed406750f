"""The simulated world: arena, robot, target, gripper geometry, procedures, noise - and its file format.

A world file is one JSON object (docs/simulator.md, "World file")::

    {"format": "khepera-hil world", "format_version": 1, "name": "paper",
     "arena": {"width_mm": 600, "height_mm": 350}, "robot": {...}, "target": {...}, "gripper": {...},
     "pickup": {...}, "release": {...}, "sensors": {...}, "motors": {...}, "controller": {...},
     "fitness_terms": {...}}

Every section and key may be left out (it then takes the paper's value, :meth:`World.paper`); an unknown
key, a wrong type, a missing or newer ``format_version`` is a :class:`~simulator.errors.WorldError` naming
the file and the key. The default world ships as package data, ``simulator/worlds/paper.json``.

The gripper geometry is the mock robot's (``mock_robot.config.MockConfig``, ``world()["gripper"]``): the
simulator and the mock must agree on where an object can be gripped; a test checks it.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any, Mapping, Union

from khepera_common.checks import positive_int
from simulator.errors import WorldError

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "BINNINGS",
    "SENSOR_NOISE_KINDS",
    "MOTOR_NOISE_KINDS",
    "Arena",
    "RobotSpec",
    "TargetSpec",
    "GripperSpec",
    "PickupSpec",
    "ReleaseSpec",
    "NoiseSpec",
    "SensorSpec",
    "MotorSpec",
    "ControllerSpec",
    "FitnessTermsSpec",
    "World",
    "load_world",
    "paper_world_path",
    "world_names",
    "world_path",
    "packaged_world_file",
    "gripper_table_changes",
    "CONTROL_STEP_S",
]

FORMAT = "khepera-hil world"
FORMAT_VERSION = 1
BINNINGS = ("nearest", "floor")
SENSOR_NOISE_KINDS = ("none", "uniform", "gaussian", "measured")
MOTOR_NOISE_KINDS = ("none", "uniform", "gaussian", "table")

PathLike = Union[str, "Path"]

CONTROL_STEP_S = 0.1
"""The control step the procedure step counts are counted in (paper 3.3: 100 ms)."""

OPTIONAL_KEYS: dict[str, Any] = {
    "target.present": True,
    "gripper.present": True,
    "sensors.noise_scale": 1.0,
    "sensors.gain_jitter": 0.0,
    "controller.action_delay_ms": 0.0,
}
"""Keys added to format 1 after its first release, and their defaults (which keep the paper's results).

:meth:`World.to_dict` writes them only when they differ from the default, so a world that uses none of
them has exactly the file, and the fingerprint (evolution runs, genomes), it had before they existed, and
an older toolkit still reads it."""


def _num(help_text: str, *, minimum: float = 0.0, strict: bool = False) -> Any:
    return {"help": help_text, "min": minimum, "strict": strict}


# ------------------------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class Arena:
    """The rectangular arena, inner size (world frame of docs/architecture.md: x along the long side)."""

    width_mm: float = field(default=600.0, metadata=_num("inner size along x (paper: 60 cm)", strict=True))
    height_mm: float = field(default=350.0, metadata=_num("inner size along y (paper: 35 cm)", strict=True))


@dataclass(frozen=True)
class RobotSpec:
    """The Khepera's body and where an epoch may start it."""

    diameter_mm: float = field(default=55.0, metadata=_num("body diameter (paper 3.1; mock)", strict=True))
    start_wall_clearance_mm: float = field(
        default=10.0, metadata=_num("at the start of an epoch the body is at least this far from every wall")
    )


@dataclass(frozen=True)
class TargetSpec:
    """The target cylinder and where a new one may appear."""

    diameter_mm: float = field(default=23.0, metadata=_num("cylinder diameter (paper 3.2: 2.3 cm)", strict=True))
    spawn_wall_clearance_mm: float = field(
        default=20.0, metadata=_num("a new target's surface is at least this far from every wall")
    )
    spawn_robot_clearance_mm: float = field(
        default=10.0,
        metadata=_num(
            "a new target's surface is at least this far from the robot body, "
            "and never inside the lowered gripper's reach"
        ),
    )
    present: bool = field(
        default=True,
        metadata={"help": "false: no target at all (not placed, not sensed, nothing to grip): e.g. obstacle avoidance"},
    )


@dataclass(frozen=True)
class GripperSpec:
    """Gripper geometry in the robot frame (x forward), copied from the mock robot (docs/mock-physics.md)."""

    head_distance_mm: float = field(default=60.0, metadata=_num("grasp point ahead of the centre", strict=True))
    finger_length_mm: float = field(default=35.0, metadata=_num("fingers span head +- length/2", strict=True))
    finger_thickness_mm: float = field(default=2.0, metadata=_num("finger and palm-bar thickness"))
    finger_opening_mm: float = field(default=48.0, metadata=_num("inner opening of the open fingers", strict=True))
    grasp_tolerance_mm: float = field(
        default=12.0, metadata=_num("grip when the target centre is within this of the head along x")
    )
    wall_grasp_margin_mm: float = field(
        default=1.0, metadata=_num("closing with the footprint over or within this of a wall is a wall grasp")
    )
    present: bool = field(
        default=True,
        metadata={"help": "false: the pick-up and release triggers are ignored (no procedure ever runs)"},
    )

    @property
    def palm_x_mm(self) -> float:
        """Inner face of the palm bar (the fingers' root), robot frame."""
        return self.head_distance_mm - self.finger_length_mm / 2

    @property
    def tip_x_mm(self) -> float:
        """Finger tips, robot frame."""
        return self.head_distance_mm + self.finger_length_mm / 2


@dataclass(frozen=True)
class PickupSpec:
    """The pick-up procedure, in control steps (paper 4.1: "move a little bit back, close, move the arm up").

    Steps: back off ``backoff_mm`` over ``backoff_steps``, lower the arm (``lower_steps``), close the
    fingers (``close_steps``; the outcome is decided at the first of them), raise the arm (``raise_steps``).
    The defaults follow the mock's motors: arm up -> down (tips at 15 mm) 0.7 s, fingers 0.5 s.
    """

    backoff_mm: float = field(default=10.0, metadata=_num("distance backed off first (Evorobot*: 10 mm)"))
    backoff_steps: int = field(default=1, metadata=_num("steps of the back-off"))
    lower_steps: int = field(default=7, metadata=_num("steps to lower the arm"))
    close_steps: int = field(default=5, metadata=_num("steps to close the fingers", minimum=1))
    raise_steps: int = field(default=7, metadata=_num("steps to raise the arm"))

    @property
    def total_steps(self) -> int:
        return self.backoff_steps + self.lower_steps + self.close_steps + self.raise_steps


@dataclass(frozen=True)
class ReleaseSpec:
    """The release procedure (paper 4.1: "move the arm down, open the gripper, and move the arm up again")."""

    lower_steps: int = field(default=7, metadata=_num("steps to lower the arm"))
    open_steps: int = field(
        default=5, metadata=_num("steps to open the fingers (the object drops at the first)", minimum=1)
    )
    raise_steps: int = field(default=7, metadata=_num("steps to raise the arm"))

    @property
    def total_steps(self) -> int:
        return self.lower_steps + self.open_steps + self.raise_steps


@dataclass(frozen=True)
class NoiseSpec:
    """A noise model: ``kind`` and its ``amplitude`` (meaning depends on where it is used)."""

    kind: str = "none"
    amplitude: float = field(
        default=0.0,
        metadata=_num(
            "uniform: half-width; gaussian: std; table: std scale; measured: the std of a pose whose table "
            "holds no spread (fewer than 2 readings, e.g. Evorobot .sam files)"
        ),
    )


@dataclass(frozen=True)
class SensorSpec:
    """IR look-up: binning of distance and angle, and the noise added after summing and clipping.

    Noise is additive on the normalised reading (0..1 = raw 0..1023): ``uniform`` adds U(-a, a),
    ``gaussian`` adds N(0, a), ``measured`` adds N(0, sd) with sd the IR tables' own standard deviation of
    the poses that make the reading (summed over the objects in range as variances; ``a`` where a pose holds
    no spread); the result is clipped to 0..1. The envelope: ``noise_scale`` multiplies the noise of every
    kind; ``gain_jitter`` j multiplies each sensor's reading, before the clip at 1, by a gain drawn per epoch
    in U(1 - j, 1 + j) (docs/simulator.md, "Sensors").
    """

    distance_binning: str = "nearest"
    angle_binning: str = "nearest"
    noise: NoiseSpec = field(default_factory=lambda: NoiseSpec("uniform", 0.05))
    noise_scale: float = field(default=1.0, metadata=_num("multiplies the noise of any kind (1: as given)"))
    gain_jitter: float = field(
        default=0.0, metadata=_num("per-epoch gain of each sensor drawn in U(1 - j, 1 + j); 0: off (below 1)")
    )


@dataclass(frozen=True)
class MotorSpec:
    """Motor noise applied to each step's (forward, lateral, turn).

    ``uniform``: each component x (1 + U(-a, a)); ``gaussian``: x (1 + N(0, a)); ``table``: each
    component + N(0, a x the cell's measured std).
    """

    noise: NoiseSpec = field(default_factory=lambda: NoiseSpec("uniform", 0.1))


@dataclass(frozen=True)
class ControllerSpec:
    """How the perceptron's outputs are read (simulator/controller.py)."""

    threshold: float = field(
        default=0.75, metadata=_num("pick-up / release output above this triggers (Evorobot*: 0.75)")
    )
    action_delay_ms: float = field(
        default=0.0,
        metadata=_num(
            "sensing-to-action delay: the first this-many ms of a step still run the previous step's motor "
            "command (0..100; 0: the command acts at once, as the paper)"
        ),
    )


@dataclass(frozen=True)
class FitnessTermsSpec:
    """Thresholds of the per-step quantities accumulated for the GA's fitness (docs/simulator.md)."""

    near_mm: float = field(default=50.0, metadata=_num("'near': target surface within this of the body", strict=True))
    front_deg: float = field(default=20.0, metadata=_num("'in front': near and |bearing| <= this", strict=True))


_SECTIONS: dict[str, type] = {
    "arena": Arena,
    "robot": RobotSpec,
    "target": TargetSpec,
    "gripper": GripperSpec,
    "pickup": PickupSpec,
    "release": ReleaseSpec,
    "sensors": SensorSpec,
    "motors": MotorSpec,
    "controller": ControllerSpec,
    "fitness_terms": FitnessTermsSpec,
}


# ------------------------------------------------------------------------------------------- the world


@dataclass(frozen=True)
class World:
    """Everything about the simulated world that is not a calibration table. Immutable; see :meth:`override`."""

    name: str = "paper"
    description: str = "Nolfi & Parisi's arena: 600 x 350 mm, one 23 mm target, a 55 mm Khepera with its gripper"
    arena: Arena = field(default_factory=Arena)
    robot: RobotSpec = field(default_factory=RobotSpec)
    target: TargetSpec = field(default_factory=TargetSpec)
    gripper: GripperSpec = field(default_factory=GripperSpec)
    pickup: PickupSpec = field(default_factory=PickupSpec)
    release: ReleaseSpec = field(default_factory=ReleaseSpec)
    sensors: SensorSpec = field(default_factory=SensorSpec)
    motors: MotorSpec = field(default_factory=MotorSpec)
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    fitness_terms: FitnessTermsSpec = field(default_factory=FitnessTermsSpec)

    def __post_init__(self) -> None:
        _validate(self, "World")

    # -- construction ---------------------------------------------------------------------------------

    @classmethod
    def paper(cls) -> "World":
        """The paper's world, read from the package file ``simulator/worlds/paper.json``."""
        return load_world(paper_world_path())

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, where: str = "world") -> "World":
        """Build from a parsed world file (missing keys take the defaults); raises :class:`WorldError`."""
        if not isinstance(data, Mapping):
            raise WorldError(f"{where}: a world file must hold a JSON object, found {type(data).__name__}")
        if "format" in data and data["format"] != FORMAT:
            raise WorldError(f"{where}: format is {data['format']!r}, expected {FORMAT!r} (not a world file?)")
        if "format_version" not in data:
            raise WorldError(f"{where}: missing 'format_version' (expected {FORMAT_VERSION})")
        version = positive_int(f"{where}: format_version", data["format_version"], error=WorldError)
        if version > FORMAT_VERSION:
            raise WorldError(
                f"{where}: format_version {version} is newer than this toolkit reads "
                f"({FORMAT_VERSION}); upgrade khepera-hil"
            )
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key in ("format", "format_version"):
                continue
            if key in ("name", "description"):
                if not isinstance(value, str):
                    raise WorldError(f"{where}: '{key}' must be a string, got {value!r}")
                kwargs[key] = value
            elif key in _SECTIONS:
                kwargs[key] = _section_from(_SECTIONS[key], value, where, key)
            else:
                raise WorldError(
                    f"{where}: unknown key {key!r} (known: format, format_version, name, "
                    f"description, {', '.join(_SECTIONS)})"
                )
        try:
            return cls(**kwargs)
        except WorldError as exc:
            raise WorldError(f"{where}: {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """The world as a world-file object (every key written)."""
        out: dict[str, Any] = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "name": self.name,
            "description": self.description,
        }
        for key in _SECTIONS:
            out[key] = dataclasses.asdict(getattr(self, key))
        for dotted, default in OPTIONAL_KEYS.items():  # written only when used (see OPTIONAL_KEYS)
            section, key = dotted.split(".")
            value = out[section][key]
            if value == default and type(value) is type(default):
                del out[section][key]
        return out

    def save(self, path: PathLike) -> Path:
        """Write the world file (JSON, two-space indent)."""
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
        return path

    def override(self, changes: Mapping[str, Any]) -> "World":
        """A copy with dotted keys changed, e.g. ``{"sensors.noise.kind": "none", "arena.width_mm": 800}``."""
        data = self.to_dict()
        for dotted, default in OPTIONAL_KEYS.items():
            section, key = dotted.split(".")
            data[section].setdefault(key, default)
        for dotted, value in changes.items():
            node: Any = data
            parts = str(dotted).split(".")
            for part in parts[:-1]:
                if not isinstance(node, dict) or part not in node or not isinstance(node[part], dict):
                    raise WorldError(f"World.override: unknown key {dotted!r}")
                node = node[part]
            if not isinstance(node, dict) or parts[-1] not in node:
                raise WorldError(f"World.override: unknown key {dotted!r}")
            node[parts[-1]] = value
        return World.from_dict(data, where="World.override")

    def noise_free(self) -> "World":
        """A copy with sensor and motor noise off (for hand-computed checks)."""
        return self.override(
            {
                "sensors.noise.kind": "none",
                "sensors.noise.amplitude": 0.0,
                "motors.noise.kind": "none",
                "motors.noise.amplitude": 0.0,
            }
        )

    def with_gripper_table(self, table: Any, *, step_s: float = CONTROL_STEP_S) -> "World":
        """A copy whose grasp window and procedure durations come from a measured gripper table.

        ``table`` is a :class:`calibration.gripper_table.GripperTable` or the path of its file
        (``khepera calibrate gripper``). See :func:`gripper_table_changes` for what changes; everything else
        (the back-off, the wall-grasp margin, the finger thickness, the arena...) stays. Raises
        :class:`WorldError` (one line naming the table) when the table holds no grip or its window cannot be a
        gripper of this world.
        """
        changes = gripper_table_changes(self, table, step_s=step_s)
        try:
            return self.override(changes)
        except WorldError as exc:
            raise WorldError(f"{_table_name(table)}: the measured gripper does not fit this world: {exc}") from None

    # -- derived --------------------------------------------------------------------------------------

    @property
    def robot_radius_mm(self) -> float:
        return self.robot.diameter_mm / 2

    @property
    def target_radius_mm(self) -> float:
        return self.target.diameter_mm / 2


def _table_name(table: Any) -> str:
    prov = getattr(table, "provenance", None)
    if isinstance(prov, dict):
        port = (prov.get("robot") or {}).get("port", "?")
        return f"gripper table ({port}, {prov.get('date', '?')})"
    return str(table)


def gripper_table_changes(world: World, table: Any, *, step_s: float = CONTROL_STEP_S) -> dict[str, Any]:
    """The dotted-key changes (:meth:`World.override`) that give ``world`` a measured gripper.

    The table's grasp window (:meth:`~calibration.gripper_table.GripperTable.window`: target-centre positions
    in the robot frame when the fingers close, ``x_lo..x_hi`` along the axis, ``y_lo..y_hi`` across) becomes
    the kernel's rule (docs/simulator.md, "The pick-up outcome": gripped when ``palm + r <= x``,
    ``|x - head| <= tolerance`` and ``|y| <= opening/2 - r``):

    * ``head_distance_mm``: the optical barrier's position the table shows (where a held target is carried),
      else where the map found the targets it carried back were held (``provenance.held_at_mm``), else the
      world's own; kept within ``x_lo .. (x_lo + x_hi)/2`` so the rule can express the window;
    * ``finger_length_mm = 2 (head - palm)`` with ``palm = x_lo - r``; ``grasp_tolerance_mm = x_hi - head``;
    * ``finger_opening_mm = 2 (half width + r)``, the half width being ``(y_hi - y_lo)/2`` (the rule is
      symmetric about the axis);
    * ``finger_thickness_mm``: the world's, or less if the palm bar would reach into the body;
    * ``pickup.lower_steps``, ``close_steps``, ``raise_steps`` and ``release.lower_steps``, ``open_steps``,
      ``raise_steps``: the median durations in control steps of ``step_s``
      (:meth:`~calibration.gripper_table.ProcedureTimes.steps`); a move not timed keeps the world's count.

    ``r`` is this world's target radius. ``description`` says which table the gripper came from.
    """
    from calibration.errors import CalibrationError
    from calibration.gripper_table import GripperTable, load_gripper_table

    if not isinstance(table, GripperTable):
        try:
            table = load_gripper_table(table)
        except CalibrationError as exc:
            raise WorldError(str(exc)) from None
    name = _table_name(table)
    w = table.window()
    if w is None:
        raise WorldError(f"{name}: the gripper table holds no grip, so it gives no grasp window")
    r, R = world.target_radius_mm, world.robot_radius_mm
    palm = w.x_lo_mm - r
    if palm <= R:
        raise WorldError(
            f"{name}: the measured window starts {w.gap_lo_mm:g} mm from the body, which leaves no "
            "room for the palm bar (the fingers' root) in front of it"
        )
    held = table.provenance.get("held_at_mm")
    head = (
        w.barrier_x_mm
        if w.barrier_x_mm is not None
        else float(held)
        if isinstance(held, (int, float))
        else world.gripper.head_distance_mm
    )
    head = min(max(head, w.x_lo_mm), (w.x_lo_mm + w.x_hi_mm) / 2.0)
    thickness = min(world.gripper.finger_thickness_mm, palm - R)
    changes: dict[str, Any] = {
        "gripper.head_distance_mm": round(head, 6),
        "gripper.finger_length_mm": round(2.0 * (head - palm), 6),
        "gripper.grasp_tolerance_mm": round(w.x_hi_mm - head, 6),
        "gripper.finger_opening_mm": round(2.0 * (w.half_width_mm + r), 6),
        "gripper.finger_thickness_mm": round(thickness, 6),
    }
    steps = table.times().steps(step_s)
    for section, keys in (
        ("pickup", (("lower", "lower_steps"), ("close", "close_steps"), ("raise", "raise_steps"))),
        ("release", (("lower", "lower_steps"), ("open", "open_steps"), ("raise", "raise_steps"))),
    ):
        for move, key in keys:
            if steps[move] is not None:
                changes[f"{section}.{key}"] = int(steps[move])
    changes["description"] = (
        f"{world.description}; gripper measured: {name}, window x {w.x_lo_mm:g}..{w.x_hi_mm:g} "
        f"mm, |y| <= {w.half_width_mm:g} mm"
    )
    return changes


def paper_world_path() -> Path:
    """The package file holding the paper's world."""
    return Path(str(resources.files("simulator").joinpath("worlds", "paper.json")))


def world_names() -> tuple[str, ...]:
    """The worlds that ship with the package (``simulator/worlds/NAME.json``): ``paper``, ``evorobot``."""
    folder = resources.files("simulator").joinpath("worlds")
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json")))


def world_path(name_or_path: PathLike) -> Path:
    """A world file: an existing path as it is, else the packaged world of that name (``paper``,
    ``evorobot``: :func:`world_names`); anything else is a one-line :class:`WorldError`."""
    path = Path(name_or_path)
    packaged = path.parts[-3:-1] == ("simulator", "worlds") and path.stem in world_names()
    if packaged and not path.exists():  # a packaged world as a run or genome names it (see packaged_world_file)
        return Path(str(resources.files("simulator").joinpath("worlds", path.name)))
    if path.exists() or path.suffix or len(path.parts) > 1:
        return path
    if str(name_or_path) in world_names():
        return Path(str(resources.files("simulator").joinpath("worlds", f"{name_or_path}.json")))
    raise WorldError(
        f"{name_or_path}: no such world file, and no packaged world of that name "
        f"(the packaged worlds: {', '.join(world_names())})"
    )


def packaged_world_file(path: PathLike) -> str:
    """How a run or a genome names a world file: a packaged world as ``simulator/worlds/NAME.json`` (which
    :func:`world_path` finds on any machine), any other file as given."""
    p = Path(path)
    try:
        inside = p.resolve().parent == Path(str(resources.files("simulator").joinpath("worlds"))).resolve()
    except OSError:
        inside = False
    return f"simulator/worlds/{p.name}" if inside and p.stem in world_names() else str(path)


def load_world(path: PathLike) -> World:
    """Read a world file, or a packaged world by name (:func:`world_path`); every fault is a one-line
    :class:`WorldError` naming the file."""
    path = world_path(path)
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise WorldError(f"{where}: world file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise WorldError(f"{where}: cannot read the world file ({exc})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise WorldError(f"{where}: line {exc.lineno}: not valid JSON ({exc.msg})") from None
    return World.from_dict(data, where=where)


# ------------------------------------------------------------------------------------------- checking


def _section_from(cls: type, value: Any, where: str, path: str) -> Any:
    """One section of a world file; ``where`` names the file, ``path`` the dotted key."""
    if not isinstance(value, Mapping):
        raise WorldError(f"{where}: '{path}' must be an object, got {value!r}")
    known = {f.name: f for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, item in value.items():
        if key not in known:
            raise WorldError(f"{where}: unknown key '{path}.{key}' (known in '{path}': {', '.join(known)})")
        if key == "noise":
            kwargs[key] = _section_from(NoiseSpec, item, where, f"{path}.{key}")
        else:
            kwargs[key] = _coerce(known[key], item, f"{where}: '{path}.{key}'")
    return cls(**kwargs)


def _coerce(f: dataclasses.Field, value: Any, where: str) -> Any:
    kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    if kind == "bool":
        if not isinstance(value, bool):
            raise WorldError(f"{where} must be true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise WorldError(f"{where} must be a string, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise WorldError(f"{where} must be a number, got {value!r}")
    if kind == "int":
        if isinstance(value, float) and not value.is_integer():
            raise WorldError(f"{where} must be a whole number of steps, got {value!r}")
        return int(value)
    return float(value)


def _check_fields(obj: Any, where: str) -> None:
    for f in fields(obj):
        value = getattr(obj, f.name)
        meta = f.metadata
        name = f"{where}.{f.name}" if where else f.name
        if dataclasses.is_dataclass(value):
            _check_fields(value, name)
            continue
        if isinstance(value, str) or f.type in ("bool", bool):
            if f.type in ("bool", bool) and not isinstance(value, bool):
                raise WorldError(f"{name} must be true or false, got {value!r}")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise WorldError(f"{name} must be a finite number, got {value!r}")
        if meta.get("strict") and value <= meta.get("min", 0.0):
            raise WorldError(f"{name} must be > {meta.get('min', 0.0):g}, got {value!r}")
        if not meta.get("strict") and value < meta.get("min", 0.0):
            raise WorldError(f"{name} must be >= {meta.get('min', 0.0):g}, got {value!r}")
        if f.type in ("int", int) and not float(value).is_integer():
            raise WorldError(f"{name} must be a whole number, got {value!r}")


def _validate(w: World, where: str) -> None:
    for key in _SECTIONS:
        section = getattr(w, key)
        if not isinstance(section, _SECTIONS[key]):
            raise WorldError(f"{where}.{key} must be a {_SECTIONS[key].__name__}, got {section!r}")
    _check_fields(w, "")
    s, m = w.sensors, w.motors
    for name, value in (("sensors.distance_binning", s.distance_binning), ("sensors.angle_binning", s.angle_binning)):
        if value not in BINNINGS:
            raise WorldError(f"{name} must be one of {BINNINGS}, got {value!r}")
    if s.noise.kind not in SENSOR_NOISE_KINDS:
        raise WorldError(f"sensors.noise.kind must be one of {SENSOR_NOISE_KINDS}, got {s.noise.kind!r}")
    if m.noise.kind not in MOTOR_NOISE_KINDS:
        raise WorldError(f"motors.noise.kind must be one of {MOTOR_NOISE_KINDS}, got {m.noise.kind!r}")
    if not 0.0 < w.controller.threshold < 1.0:
        raise WorldError(
            f"controller.threshold must lie strictly between 0 and 1 (logistic outputs), got {w.controller.threshold!r}"
        )
    if not s.gain_jitter < 1.0:
        raise WorldError(f"sensors.gain_jitter must be below 1 (a gain 1 +- j stays positive), got {s.gain_jitter!r}")
    step_ms = 1000.0 * CONTROL_STEP_S
    if w.controller.action_delay_ms > step_ms:
        raise WorldError(
            f"controller.action_delay_ms must be at most one control step ({step_ms:g} ms), "
            f"got {w.controller.action_delay_ms!r}"
        )
    if w.fitness_terms.front_deg > 180:
        raise WorldError(f"fitness_terms.front_deg must be <= 180, got {w.fitness_terms.front_deg!r}")
    g, r_robot, r_target = w.gripper, w.robot_radius_mm, w.target_radius_mm
    if g.finger_opening_mm <= w.target.diameter_mm:
        raise WorldError(
            f"gripper.finger_opening_mm ({g.finger_opening_mm:g}) must exceed target.diameter_mm "
            f"({w.target.diameter_mm:g}), else nothing fits between the fingers"
        )
    if g.palm_x_mm - g.finger_thickness_mm < r_robot:
        raise WorldError(
            "gripper: the palm bar (head_distance_mm - finger_length_mm/2 - finger_thickness_mm) "
            f"reaches into the body (radius {r_robot:g} mm)"
        )
    if w.pickup.backoff_steps == 0 and w.pickup.backoff_mm != 0:
        raise WorldError("pickup.backoff_steps must be >= 1 when pickup.backoff_mm is not 0")
    a = w.arena
    robot_room = 2 * (r_robot + w.robot.start_wall_clearance_mm)
    if robot_room >= min(a.width_mm, a.height_mm):
        raise WorldError(
            f"arena ({a.width_mm:g} x {a.height_mm:g} mm) is too small for the robot with "
            f"robot.start_wall_clearance_mm={w.robot.start_wall_clearance_mm:g}"
        )
    target_room = 2 * (r_target + w.target.spawn_wall_clearance_mm)
    reach = g.tip_x_mm + r_target + w.target.spawn_robot_clearance_mm
    if w.target.present and target_room >= min(a.width_mm, a.height_mm) or a.width_mm - target_room < reach:
        raise WorldError(
            f"arena ({a.width_mm:g} x {a.height_mm:g} mm) is too small to place a target away from "
            "the walls and out of the robot's reach (target.spawn_*_clearance_mm)"
        )
