"""The replication's report (``OUT/report.md``): Markdown rendered from the results of
:func:`replication.run.replicate`."""

from __future__ import annotations

import math
import os
import platform
import shlex
import statistics
import sys
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from evolve.report import METRICS, PAPER
from khepera_common.files import PathLike, atomic_write_text
from replication.run import SetResult
from replication.settings import STAGES, ReplicationError

__all__ = ["machine_info", "portable_command", "replicate_report", "stage_total"]


def portable_command(command: str, out: PathLike) -> str:
    """The command line with no folder of this machine in it: an absolute path inside the output folder
    becomes ``OUT/...`` (``OUT`` alone for the folder itself), one inside the current folder becomes
    relative to it, and any other absolute path keeps only its last part (``.../salsa-farsa2``)."""
    base = Path(out).resolve()
    cwd = Path.cwd().resolve()
    words = []
    for word in shlex.split(command):
        p = Path(word)
        if p.is_absolute():
            p = p.resolve()
            if p == base or base in p.parents:
                word = "OUT" + ("/" + p.relative_to(base).as_posix() if p != base else "")
            elif cwd in p.parents:
                word = p.relative_to(cwd).as_posix()
            else:
                word = ".../" + p.name
        words.append(shlex.quote(word))
    return " ".join(words)


def machine_info() -> dict[str, Any]:
    """The machine, for the report: cores, platform, Python, the toolkit's version."""
    from evolve import __version__
    from evolve.evaluator import cores

    return {
        "cores": cores(),
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": sys.version.split()[0],
        "toolkit": f"khepera-hil {__version__}",
        "load_average": _load(),
    }


def _load() -> Optional[list[float]]:
    """The load average over 1, 5 and 15 minutes (other work on the machine), None where unknown."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):  # pragma: no cover - not on this platform
        return None


def _load_text(m: Mapping[str, Any]) -> str:
    parts = []
    for key, when in (("load_average_start", "at the start"), ("load_average", "at the end")):
        v = m.get(key)
        if v:
            parts.append(f"{when} {', '.join(f'{x:g}' for x in v)}")
    return f"; load average (1, 5, 15 min: other work on the machine) {' and '.join(parts)}" if parts else ""


def _f(v: Optional[float], digits: int = 2, pct: bool = False) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.{1 if pct else digits}f}" + (" %" if pct else "")


def _cell(key: str, v: float, integer: bool = False) -> str:
    pct = key.endswith("pct")
    if integer and not pct and v == v:
        return str(int(round(v)))
    return _f(v, 2, pct)


_SHORT = {
    "released_outside": "objects released outside",
    "failed_grasps_pct": "failed grasps (% of attempts)",
    "released_inside_pct": "releases inside (% of releases)",
    "wall_grasps": "wall grasps",
    "wall_contacts": "wall contacts",
}


def _paper_robot(key: str) -> str:
    return {
        "released_outside": "best 6; every individual >= 2",
        "failed_grasps_pct": "best: 0 % (never failed)",
        "released_inside_pct": "-",
        "wall_grasps": "best: 0 (never)",
        "wall_contacts": "-",
    }[key]


def _paper_sim(key: str) -> str:
    v = PAPER[key]
    return '"very unfrequent"' if v is None else _cell(key, v)


def _ratio(v: Optional[float]) -> str:
    return "n/a" if v is None else f"{v:.2f}"


def _lives_cell(values: Sequence[float]) -> str:
    return " ".join(str(int(round(v))) if float(v).is_integer() else f"{v:.1f}" for v in values)


def _lives_text(s: Any) -> str:
    """Which robot lives ran where."""
    virtual = s.robot_lives - s.pty_lives
    parts = []
    if s.pty_lives:
        which = "life 0" if s.pty_lives == 1 else f"lives 0..{s.pty_lives - 1}"
        parts.append(f"{which} over a pty at time scale {s.time_scale:g}")
    if virtual:
        parts.append(f"{virtual} on the in-process mock's virtual clock")
    return "; ".join(parts)


def _set_section(res: SetResult) -> list[str]:
    s = res.settings
    ts = res.table_set
    life = f"{s.epochs} x {s.steps} = {s.life_steps:,} steps"
    lines = [f"## Table set `{res.label}`, world `{res.world}`", ""]
    lines += [
        f"Tables: {ts.origin}. Files in `{res.label}/tables/`: "
        + ", ".join(f"`{n}` sha256 `{d}`" for n, d in sorted(ts.source.files.items()))
        + f"; set sha256 `{ts.source.sha256}`. World: `{res.world}` ({res.world_file}).",
        "",
    ]
    for note in ts.notes:
        lines += [f"Note: {note}.", ""]
    fresh = res.fresh or {}
    checked = (
        f"checked against {fresh.get('evaluation_seeds_checked', 0):,} of them"
        if fresh.get("fresh")
        else "NOT FRESH, see results.json"
    )
    lines += [
        f"Evolution: `{res.name}/run/` ({s.replicates} replicates x {s.generations} generations; evaluator: "
        f"{res.evaluator}). Simulation test on fresh lives: {s.trials} lives of {life} per individual, simulator "
        f"seeds {s.seed}..{s.seed + s.trials - 1} (`{res.name}/sim_test.json`; figures per life, the mean over the "
        f"lives; none of the seeds is an evaluation seed of the evolution: {checked}). "
        f"Robot: {s.robot_lives} lives of {life} per individual on the mock robot, life k starting where the "
        f"simulator's seed {s.seed} + k does; {_lives_text(s)} (`{res.name}/download/repNN/lifeK.csv` and "
        "`.json`). "
        + (
            ""
            if s.life_steps == 2500
            else f"The paper's life is 2,500 steps (5 x 500); these figures are per life of {s.life_steps:,} steps, "
            "not rescaled. "
        ),
        "",
    ]
    # the side-by-side table
    head = ["replicate", "in evolution"]
    for key, _ in METRICS:
        head += [f"{_SHORT[key]}: sim", "robot"]
    lines += [
        "### Simulation and robot, per replicate",
        "",
        "In evolution: objects released outside by the individual in the life it was selected in (the last "
        "generation's best; biased upwards). Simulation: the mean per life over the fresh test's "
        f"{s.trials} lives. Robot: the mock's ground truth (its supervisor's events), the mean per life over "
        f"its {s.robot_lives} lives.",
        "",
    ]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    by_rep = {t.replicate: t for t in res.robot}
    evo = {e["replicate"]: e for e in res.evolution}
    for t in res.sim:
        rt = by_rep.get(t.replicate)
        cells = [f"rep{t.replicate:02d}" + (" (best)" if t.replicate == res.best_replicate else "")]
        cells.append(str(evo[t.replicate]["released_outside_in_evolution"]) if t.replicate in evo else "-")
        for key, _ in METRICS:
            cells.append(_cell(key, t.metric(key)))
            if rt is None or not rt.complete:
                cells.append("-" if rt is None else f"n/a ({rt.lives[0].status})")
            else:
                cell = _cell(key, rt.as_test().metric(key))
                n = len(rt.done)
                cells.append(cell if n == len(rt.lives) else f"{cell} ({n}/{len(rt.lives)} lives)")
        lines.append("| " + " | ".join(cells) + " |")
    ss, rs = res.sim_summary, res.robot_summary()
    lines.append(
        f"| **mean** | {res.evolution_mean():.2f} | "
        + " | ".join(f"{_cell(k, ss[k][0])} | {_cell(k, rs[k][0])}" for k, _ in METRICS)
        + " |"
    )
    lines.append(
        "| range | "
        + f"{min(e['released_outside_in_evolution'] for e in res.evolution)} - "
        + f"{max(e['released_outside_in_evolution'] for e in res.evolution)} | "
        + " | ".join(
            f"{_cell(k, ss[k][1])} - {_cell(k, ss[k][2])} | {_cell(k, rs[k][1])} - {_cell(k, rs[k][2])}"
            for k, _ in METRICS
        )
        + " |"
    )
    lines.append(
        "| paper | 6.6 (test not said) | "
        + " | ".join(f"{_paper_sim(k)} | {_paper_robot(k)}" for k, _ in METRICS)
        + " |"
    )
    lines.append("")
    rb = res.robot_best()
    if rb is not None:
        bt = rb.as_test()
        lines += [
            f"On the robot, the best individual (most objects outside per life, then fewest failed grasps) is "
            f"rep{rb.replicate:02d}: {_f(bt.metric('released_outside'))} objects released outside per life "
            f"(paper: 6), failed grasps {_f(bt.metric('failed_grasps_pct'), pct=True)} (paper: never failed), "
            f"{_f(bt.metric('wall_grasps'))} wall grasps per life (paper: never).",
            "",
        ]
    incomplete = [(t.replicate, x) for t in res.robot for x in t.lives if not x.complete]
    if incomplete:
        lines += [
            f"{len(incomplete)} robot life(s) did not complete ("
            + "; ".join(f"rep{r:02d} life {x.life}: {x.status}" for r, x in incomplete)
            + "); they are left out of the means, and so are their simulated lives in the transfer.",
            "",
        ]
    lines += _transfer_section(res)
    lines += _judge_section(res)
    lines += [
        "### Figures",
        "",
        f"Best individual: rep{res.best_replicate:02d} (most objects released outside in the simulation test; "
        "ties: the lower replicate); on the robot, its life 0.",
        "",
    ]
    for p in res.figures:
        lines.append(f"![{res.name} {p.stem}]({res.name}/{p.name})")
    lines.append("")
    return lines


def _transfer_section(res: SetResult) -> list[str]:
    s = res.settings
    tr = res.transfer.get("individuals") or {}
    overall = res.transfer.get("overall")
    lines = [
        "### Transfer: robot / simulation on matched starts",
        "",
        f"Each robot life k against the simulator's life with the same seed ({s.seed} + k: every epoch starts "
        "at the same poses); objects released outside per life (the robot's lives in order, life 0 "
        + ("over the pty" if s.pty_lives else "on the virtual clock")
        + ") and the fitness of the events alone (the GA's formula with the terms a robot cannot measure set to "
        "0, `harness.scoring`, the same on both sides). Ratio: the robot's mean over the simulation's.",
        "",
        "| replicate | robot: objects per life | sim: objects per life | robot mean | sim mean | objects ratio | "
        "robot fitness | sim fitness | fitness ratio |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key in sorted(tr):
        t = tr[key]
        per = t["per_life"]
        lines.append(
            f"| {key} | {_lives_cell([p['robot_objects'] for p in per])} | "
            f"{_lives_cell([p['sim_objects'] for p in per])} | {t['robot']['objects']:.2f} | "
            f"{t['sim']['objects']:.2f} | {_ratio(t['objects_ratio'])} | {_f(t['robot']['fitness'])} | "
            f"{_f(t['sim']['fitness'])} | {_ratio(t['fitness_ratio'])} |"
        )
    if overall:
        fl = overall["floor"]
        lines.append(
            f"| **over all** | | | {overall['robot']['objects']:.2f} | {overall['sim']['objects']:.2f} | "
            f"**{_ratio(overall['objects_ratio'])}** | {_f(overall['robot']['fitness'])} | "
            f"{_f(overall['sim']['fitness'])} | **{_ratio(overall['fitness_ratio'])}** |"
        )
        lines += [
            "",
            f"Transfer over all: {_ratio(overall['objects_ratio'])} of the simulated objects and "
            f"{_ratio(overall['fitness_ratio'])} of the fitness. The floor (the weakest individual on the robot): "
            f"{fl['individual']}, {fl['objects']:.2f} objects per life (in simulation {fl['sim_objects']:.2f}); "
            f"the lowest single robot life carried {_lives_cell([fl['lowest_life']])} (paper: every individual at "
            "least 2, in one life).",
        ]
        by_clock = {}
        for t in res.robot:
            for x in t.done:
                by_clock.setdefault(x.clock, []).append(x.truth.get("release_outside", 0))
        if len(by_clock) > 1:
            lines.append(
                "By clock, objects per life on the robot: "
                + "; ".join(
                    f"{len(v)} {'pty' if c == 'pty' else 'virtual-clock'} lives {np.mean(v):.2f}"
                    for c, v in sorted(by_clock.items())
                )
                + " (the pty lives meet the host's timing: overruns below)."
            )
    lines.append("")
    return lines


def _judge_section(res: SetResult) -> list[str]:
    s = res.settings
    lines = [
        "### On the robot: the harness judge beside the ground truth, and the 100 ms loop",
        "",
        "The judge (`--judge sensors`) is what a real robot's sensors tell (docs/harness.md); its figures (mean "
        "per life over the lives) beside the ground truth's above. Agreement: procedures whose judged outcome "
        f"is the mock's, over all lives. Overruns and cycle times: the pty life at time scale {s.time_scale:g} "
        "(the virtual clock's lives cannot overrun).",
        "",
    ]
    head = (
        ["replicate", "lives completed"]
        + [f"judge: {_SHORT[k]}" for k, _ in METRICS]
        + ["pick-up agreement", "release agreement", "pty: overruns / cycles", "pty: cycle median / p99 (ms)"]
    )
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for rt in res.robot:
        acc = rt.accuracy()

        def agree(name: str, acc: Mapping[str, Any] = acc) -> str:
            a = acc.get(name)
            return f"{a['correct']}/{a['total']}" if a else "-"

        tm = rt.timing("pty")
        med, p99 = tm.get("cycle_median_s"), tm.get("cycle_p99_s")
        cells = [f"rep{rt.replicate:02d}", f"{len(rt.done)}/{len(rt.lives)}"]
        if rt.complete:
            jt = rt.as_test("judge")
            cells += [_cell(k, jt.metric(k)) for k, _ in METRICS]
        else:
            cells += ["n/a"] * len(METRICS)
        cells += [
            agree("pickup_outcome"),
            agree("release_outcome"),
            f"{tm['overruns']} / {tm['cycles']}" if tm["lives"] else "-",
            f"{_f(None if med is None else med * 1000, 1)} / {_f(None if p99 is None else p99 * 1000, 1)}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    js = res.robot_summary("judge")
    total: dict[str, list[int]] = {"pickup_outcome": [0, 0], "release_outcome": [0, 0]}
    for rt in res.robot:
        for name, a in rt.accuracy().items():
            if name in total:
                total[name][0] += a["correct"]
                total[name][1] += a["total"]

    def overall(name: str) -> str:
        c, n = total[name]
        return f"{c}/{n} ({100.0 * c / n:.1f} %)" if n else "-"

    lines.append(
        "| **mean** (agreement: all) | | "
        + " | ".join(_cell(k, js[k][0]) for k, _ in METRICS)
        + f" | {overall('pickup_outcome')} | {overall('release_outcome')} | | |"
    )
    lines.append("")
    return lines


def _worlds_section(results: Sequence[SetResult]) -> list[str]:
    """The placements (worlds) and table sets side by side."""
    s = results[0].settings
    lines = [
        "## The placements side by side",
        "",
        f"Per table set and world, the means over the replicates, objects released outside per life: in evolution "
        f"(the last generation's best in the life it was selected in: biased upwards), in the fresh simulation "
        f"test ({s.trials} lives), on the robot ({s.robot_lives} lives, the mock's ground truth), the transfer "
        "(robot / simulation on matched starts, for objects and fitness) and the floor (the weakest individual on "
        "the robot, objects per life). The paper says only that its 6.6 is the average of the 10 best "
        "individuals of the last generation, not whether it was their selection life or a new test.",
        "",
        "| table set / world | in evolution | simulation (fresh) | robot | transfer: objects | transfer: fitness | "
        "floor | failed grasps: sim / robot | wall grasps: sim / robot |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        ss, rs = r.sim_summary, r.robot_summary()
        o = r.transfer.get("overall") or {}
        fl = o.get("floor") or {}
        lines.append(
            f"| {r.label} / {r.world}{' (default)' if r.world == world_default(results) else ''} | "
            f"{r.evolution_mean():.2f} | {_cell('released_outside', ss['released_outside'][0])} | "
            f"{_cell('released_outside', rs['released_outside'][0])} | {_ratio(o.get('objects_ratio'))} | "
            f"{_ratio(o.get('fitness_ratio'))} | "
            + (f"{fl['objects']:.2f} ({fl['individual']})" if fl else "n/a")
            + f" | {_cell('failed_grasps_pct', ss['failed_grasps_pct'][0])} / "
            f"{_cell('failed_grasps_pct', rs['failed_grasps_pct'][0])} | {_cell('wall_grasps', ss['wall_grasps'][0])} "
            f"/ {_cell('wall_grasps', rs['wall_grasps'][0])} |"
        )
    lines.append(
        "| paper | 6.6 (which test not said) | 6.6 | best 6 | - | - | 2 (every individual >= 2) | 2.0 % / best 0 % | "
        "0.00 / best 0 |"
    )
    lines.append("")
    return lines


def stage_total(result: SetResult) -> float:
    """The seconds of a table set and world's stages."""
    return sum(result.timings.get(st, 0.0) for st in STAGES)


def world_default(results: Sequence[SetResult]) -> str:
    """The replication's default world: the first of its settings' worlds (by name)."""
    return results[0].world


def replicate_report(
    out: PathLike,
    results: Sequence[SetResult],
    *,
    command: str = "",
    started: str = "",
    notices: Sequence[str] = (),
    total_s: Optional[float] = None,
    machine: Optional[Mapping[str, Any]] = None,
) -> Path:
    """Write ``OUT/report.md`` from the results of :func:`replicate` (one per table set and world); returns its
    path."""
    if not results:
        raise ReplicationError("nothing to report: no table set was run")
    from replication.settings import experiment_of

    out = Path(out)
    s = results[0].settings
    m = dict(machine) if machine is not None else machine_info()
    experiment = experiment_of(s.experiment)
    ga = experiment.ga.replace(generations=s.generations)
    worlds = list(dict.fromkeys(r.world for r in results))
    virtual = s.robot_lives - s.pty_lives
    lines = ["# Replication of Nolfi & Parisi: evolution, simulation and the (mock) robot", ""]
    lines += [
        "## How it was made",
        "",
        f"- command: `{portable_command(command, out) or 'khepera replicate'}`",
        f"- started: {started or '-'}" + (f"; total {total_s:.1f} s" if total_s is not None else ""),
        f"- machine: {m.get('cores')} cores usable ({m.get('cpu_count')} CPUs), {m.get('platform')}, "
        f"{m.get('processor')}, Python {m.get('python')}, {m.get('toolkit')}" + _load_text(m),
        f"- seed S = {s.seed}: evolution replicate r uses `SeedSequence({s.seed}).spawn(r + 1)[r]`; simulation "
        f"test seeds {s.seed}..{s.seed + s.trials - 1}; robot life k placement seed {s.seed} + k (its epochs start "
        f"where the simulator's life with that seed starts them) and mock robot seed {s.seed} (the same robot in "
        "every life, a new mock process or object for each life)",
        "- worlds: "
        + ", ".join(f"`{w}`" + (" (the default)" if k == 0 else "") for k, w in enumerate(worlds))
        + " (where robot and targets start: `evorobot` the target's centre at least 120 mm from the walls, as in "
        'Nolfi\'s Evorobot*; `paper` 20 mm from its surface, the paper saying only "a random position"); the '
        "harness and the mock's supervisor place by the world's rules",
        f"- evolution: experiment `{s.experiment}` ({experiment.description}); {s.replicates} replicates x "
        f"{s.generations} generations (population {ga.population} = {ga.parents} x {ga.offspring}, "
        f"{ga.epochs} x {ga.steps} steps per "
        f"life, mutation {ga.mutation_rate:g} per bit, elitism {'on' if ga.elitism else 'off'}, weight range "
        f"{ga.weight_range:g}, seed mode {ga.seed_mode}"
        + (
            f", the best {ga.reevaluate} of each generation re-evaluated on {ga.reevaluate_lives} fresh lives "
            "(beyond the paper)"
            if ga.reevaluate
            else ""
        )
        + "); fitness weights "
        + ", ".join(f"{k} {v:g}" for k, v in experiment.fitness.to_dict().items())
        + f"; {s.worker_count()} worker process(es)",
        f"- tests: simulation {s.trials} fresh lives of {s.epochs} x {s.steps} steps per individual; robot "
        f"{s.robot_lives} lives of {s.epochs} x {s.steps} steps of 100 ms per individual, judge `sensors`, "
        "placement by the mock's supervisor: "
        + (
            f"{s.pty_lives} over a pty (`khepera mock serve`, line rate at 38400 baud) at time scale "
            f"{s.time_scale:g}, up to {s.robots_at_once} robots at once"
            if s.pty_lives
            else ""
        )
        + ("; " if s.pty_lives and virtual else "")
        + (
            f"{virtual} on the in-process mock's virtual clock (`mock://`, the same line rate), "
            f"{s.worker_count()} process(es), exactly repeatable"
            if virtual
            else ""
        ),
        "- table sets: "
        + "; ".join(
            f"`{label}` sha256 `{sha}`"
            for label, sha in dict.fromkeys((r.label, r.table_set.source.sha256) for r in results)
        ),
    ]
    for n in notices:
        lines.append(f"- notice: {n}")
    lines += [
        "",
        "Time per stage, seconds (and the CPU seconds of this process and its children in it: on a machine "
        "shared with other work the time grows, the CPU seconds hardly):",
        "",
    ]
    lines.append("| table set / world | " + " | ".join(STAGES) + " | total |")
    lines.append("|" + "---|" * (len(STAGES) + 2))
    for r in results:
        cells = []
        for st in STAGES:
            cpu = r.timings.get(f"cpu: {st}")
            cells.append(
                "-" if st not in r.timings else f"{r.timings[st]:.1f}" + (f" ({cpu:.0f})" if cpu is not None else "")
            )
        cpu_total = sum(r.timings.get(f"cpu: {st}", 0.0) for st in STAGES)
        lines.append(f"| {r.name} | " + " | ".join(cells) + f" | {stage_total(r):.1f} ({cpu_total:.0f}) |")
    lines.append("")
    overruns = sum(r.pty_timing()["overruns"] for r in results)
    cycles = sum(r.pty_timing()["cycles"] for r in results)
    if s.pty_lives:
        lines += [
            f"The host's 100 ms loop over the pty at time scale {s.time_scale:g}: {overruns} of {cycles:,} cycles "
            f"overran ({100.0 * overruns / cycles if cycles else 0.0:.2f} %; details per replicate below).",
            "",
        ]
    lines += _delay_lines(results)
    lines += _worlds_section(results)
    for r in results:
        lines += _set_section(r)
    return atomic_write_text(out / "report.md", "\n".join(lines) + "\n", error=ReplicationError)


def _delay_lines(results: Sequence[Any]) -> list[str]:
    """The link's sensing-to-action delay the robot's lives logged, beside the one the simulator applied."""
    parts = []
    delays = [r.pty_timing()["sensing_to_action_median_s"] for r in results]
    for clock, what in (("pty", "over the pty"), ("virtual", "on the virtual clock")):
        d = [x.get(clock) for x in delays]
        d = [x for x in d if x is not None]
        if d:
            parts.append(f"{what} {1000.0 * statistics.median(d):.1f} ms")
    if not parts:
        return []
    applied = sorted({f"{r.action_delay_ms:g} ms" for r in results})
    sim = f"; the simulator applied {', '.join(applied)} (world setting controller.action_delay_ms)" if applied else ""
    return [
        "The link's delay from the robot reading its sensors to the motor command reaching it (the median of the "
        f"lives' medians, robot time): {', '.join(parts)}{sim}.",
        "",
    ]
