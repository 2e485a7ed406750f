"""Sensor noise from measurement and its envelope (issue 12 §3): the ``measured`` noise kind draws each
reading's noise from the IR tables' own per-pose spread (or the world's amplitude where a table holds none,
as Evorobot's .sam files), ``sensors.noise_scale`` scales any kind, ``sensors.gain_jitter`` gives every sensor
a gain per epoch. The paper's world is unchanged by all of them (tests/test_sim_noise_default.py)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from calibration.tables import DEFAULT_DISTANCES_MM, IRTable
from simulator import SimTables, Simulator, World, WorldError, load_world
from simulator.sim import sensor_noise_model, world_arrays

from test_sim_support import STAY, constant_ir, hand_motor, quiet_world

STAND = [STAY, STAY, 0, 0]


def spread_ir(object: str, mean: float, sd: float, count: int = 5) -> IRTable:
    """An IR table reading ``mean`` (raw) with standard deviation ``sd`` on every sensor at every pose."""
    shape = (len(DEFAULT_DISTANCES_MM), 180, 8)
    return IRTable(
        object=object,
        distances_mm=np.asarray(DEFAULT_DISTANCES_MM, float),
        angles_deg=np.arange(180) * 2.0,
        mean=np.full(shape, float(mean)),
        std=np.full(shape, float(sd) if count >= 2 else 0.0),
        count=np.full(shape, count, dtype=np.int64),
        measured=np.ones(shape[:2], dtype=bool),
    )


def measured_world(**changes) -> World:
    return quiet_world(**{"sensors.noise.kind": "measured", "sensors.noise.amplitude": 0.02, **changes})


def readings(sim: Simulator, x: float, y: float, steps: int = 3000, seed: int = 1) -> np.ndarray:
    """(steps, 8) readings of a robot standing at (x, y) facing +x (noise-free motors: it stays put)."""
    sim.reset(seed=seed)
    sim.place_robot(0, x, y, 0.0)
    if sim.world.target.present:
        sim.place_target(0, 560.0, 310.0 if y < 175 else 40.0)
    return np.array([sim.step(STAND).observation[0, :8] for _ in range(steps)])


def tables(wall_sd: float = 20.0, count: int = 5) -> SimTables:
    return SimTables(
        wall=spread_ir("wall", 300.0, wall_sd, count), target=constant_ir("target", 0.0), motor=hand_motor()
    )


def test_measured_noise_has_the_tables_spread_one_wall_and_a_corner():
    sim = Simulator(tables(wall_sd=20.0), measured_world())
    one = readings(sim, 300.0, 27.5 + 20.0)  # only the bottom wall in range (20 mm gap)
    assert one.mean(axis=0) == pytest.approx(np.full(8, 300 / 1023), abs=0.003)
    assert one.std(axis=0) == pytest.approx(np.full(8, 20 / 1023), rel=0.06)
    corner = readings(sim, 27.5 + 20.0, 27.5 + 20.0)  # two walls: the variances add
    assert corner.mean(axis=0) == pytest.approx(np.full(8, 600 / 1023), abs=0.004)
    assert corner.std(axis=0) == pytest.approx(np.full(8, np.sqrt(2) * 20 / 1023), rel=0.06)
    free = readings(sim, 300.0, 175.0, steps=50)  # nothing in range: no reading, no spread
    assert np.all(free == 0.0)


def test_noise_scale_multiplies_the_measured_and_the_uniform_noise():
    sim = Simulator(tables(wall_sd=20.0), measured_world(**{"sensors.noise_scale": 2.5}))
    assert readings(sim, 300.0, 47.5).std(axis=0) == pytest.approx(np.full(8, 50 / 1023), rel=0.06)
    uniform = quiet_world(**{"sensors.noise.kind": "uniform", "sensors.noise.amplitude": 0.1})
    for scale in (1.0, 0.25):
        sim = Simulator(tables(wall_sd=0.0), uniform.override({"sensors.noise_scale": scale}))
        dev = readings(sim, 300.0, 47.5) - 300 / 1023
        assert np.abs(dev).max() <= 0.1 * scale + 1e-12 and np.abs(dev).max() > 0.09 * scale
    off = Simulator(tables(wall_sd=20.0), measured_world(**{"sensors.noise_scale": 0.0}))
    assert np.all(readings(off, 300.0, 47.5, steps=20) == np.float64(300 / 1023))


def test_tables_without_spread_fall_back_to_the_amplitude_and_say_so():
    flat = tables(count=1)  # one reading per pose, as Evorobot's .sam files
    assert not flat.has_spread and tables().has_spread
    with pytest.warns(UserWarning, match="hold no spread .* sd sensors.noise.amplitude = 0.02"):
        sim = Simulator(flat, measured_world())
    assert "hold no spread" in sensor_noise_model(flat, measured_world())
    assert readings(sim, 300.0, 47.5).std(axis=0) == pytest.approx(np.full(8, 0.02), rel=0.06)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Simulator(tables(), measured_world())  # tables with a spread: no warning
    assert "per-pose sd" in sensor_noise_model(tables(), measured_world())


def test_the_sd_rides_beside_the_mean_only_for_the_measured_noise():
    t = tables(wall_sd=20.0)
    irw, irt = world_arrays(t, measured_world())[:2]
    assert irw.shape == (20, 180, 16) and irt.shape == (20, 180, 16)
    assert np.all(irw[..., :8] == np.float64(300 / 1023)) and np.all(irw[..., 8:] == np.float64(20 / 1023))
    assert np.all(irt[..., 8:] == 0.02)  # constant_ir holds one reading per pose: the world's amplitude
    plain = world_arrays(t, quiet_world())[0]
    assert plain.shape == (20, 180, 8)


def test_gain_jitter_gives_each_sensor_one_gain_per_epoch():
    j = 0.2
    sim = Simulator(tables(wall_sd=0.0), quiet_world(**{"sensors.gain_jitter": j}))
    gains = []
    for epoch in range(6):
        sim.reset(seed=3, epoch=epoch)
        sim.place_robot(0, 300.0, 47.5, 0.0)
        sim.place_target(0, 560.0, 310.0)
        obs = np.array([sim.step(STAND).observation[0, :8] for _ in range(5)])
        assert np.all(obs == obs[0])  # constant within the epoch
        gains.append(obs[0] / (300 / 1023))
    g = np.array(gains)
    assert np.all((g >= 1 - j - 1e-9) & (g <= 1 + j + 1e-9))
    assert len(np.unique(np.round(g, 9))) == g.size  # every sensor and epoch its own gain
    assert g.std() > 0.05
    # the gains are drawn after the pose and the target: the epoch starts where it starts without jitter
    plain = Simulator(tables(wall_sd=0.0), quiet_world())
    for epoch in range(3):
        sim.reset(seed=3, epoch=epoch)
        plain.reset(seed=3, epoch=epoch)
        assert sim.state() == plain.state()


def test_gain_jitter_is_applied_before_the_clip_at_full_scale():
    sim = Simulator(
        SimTables(wall=spread_ir("wall", 1023.0, 0.0), target=constant_ir("target", 0.0), motor=hand_motor()),
        quiet_world(**{"sensors.gain_jitter": 0.3}),
    )
    obs = readings(sim, 300.0, 47.5, steps=1)[0]
    assert obs.max() == 1.0 and obs.min() < 1.0  # gains above 1 saturate, below 1 read less


def test_same_seed_same_noise_other_seed_other_noise_and_evaluate_equals_stepping(default_tables_dir):
    from simulator import FIXED_WEIGHTS, load_tables

    t = load_tables(default_tables_dir)
    w = World.paper().override(
        {"sensors.noise.kind": "measured", "sensors.noise_scale": 1.5, "sensors.gain_jitter": 0.1}
    )
    sim = Simulator(t, w)
    genomes = np.tile(FIXED_WEIGHTS, (4, 1))
    a = sim.evaluate(genomes, epochs=2, steps=200, seed=5)
    assert a == sim.evaluate(genomes, epochs=2, steps=200, seed=5)
    assert a != sim.evaluate(genomes, epochs=2, steps=200, seed=6)
    trace = sim.run(FIXED_WEIGHTS, epochs=2, steps=200, seed=5, stream_id=2)
    for k in a.terms:
        np.testing.assert_array_equal(trace.result.terms[k][0], a.terms[k][2])
    np.testing.assert_array_equal(trace.result.events[0], a.events[2])


@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"sensors.gain_jitter": 1.0}, "sensors.gain_jitter must be below 1"),
        ({"sensors.gain_jitter": -0.1}, "sensors.gain_jitter must be >= 0"),
        ({"sensors.noise_scale": -1}, "sensors.noise_scale must be >= 0"),
        ({"sensors.noise.kind": "measure"}, "sensors.noise.kind must be one of"),
    ],
)
def test_bad_envelope_settings_are_one_line_naming_the_key(changes, fragment):
    with pytest.raises(WorldError, match=fragment):
        World.paper().override(changes)


def test_the_new_keys_are_written_only_when_used(tmp_path):
    paper = World.paper()
    assert "noise_scale" not in paper.to_dict()["sensors"] and "gain_jitter" not in paper.to_dict()["sensors"]
    w = paper.override({"sensors.noise.kind": "measured", "sensors.gain_jitter": 0.1, "sensors.noise_scale": 2})
    again = load_world(w.save(tmp_path / "w.json"))
    assert again == w and again.sensors.gain_jitter == 0.1 and again.sensors.noise_scale == 2.0
