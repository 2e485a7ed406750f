"""The replication evolves an experiment's GA and fitness: transfer.toml by default, paper.toml on request."""

from __future__ import annotations

import pytest

from replication.settings import DEFAULT_EXPERIMENT, ReplicationError, ReplicationSettings, experiment_of


def test_the_default_is_the_transfer_experiment_and_it_differs_from_the_paper_only_beyond_the_paper():
    assert ReplicationSettings().experiment == DEFAULT_EXPERIMENT == "transfer"
    transfer, paper = experiment_of("transfer"), experiment_of("paper")
    assert transfer.world == "evorobot" and paper.world == "paper"
    assert (transfer.ga.reevaluate, transfer.ga.reevaluate_lives) == (10, 5) and paper.ga.reevaluate == 0
    assert (transfer.fitness.failed_pickup, transfer.fitness.wall_grasp) == (3.0, 5.0)
    assert (paper.fitness.failed_pickup, paper.fitness.wall_grasp) == (0.0, 0.0)
    # everything else is the paper's
    assert transfer.ga.replace(reevaluate=0, reevaluate_lives=paper.ga.reevaluate_lives) == paper.ga
    assert transfer.fitness.replace(failed_pickup=0.0, wall_grasp=0.0) == paper.fitness


def test_an_experiment_the_replication_cannot_run_is_refused_in_one_line():
    with pytest.raises(ReplicationError, match="obstacle_avoidance: the replication evolves the paper's perceptron"):
        ReplicationSettings(experiment="obstacle_avoidance")
    with pytest.raises(ReplicationError, match="--experiment"):
        ReplicationSettings(experiment="no-such-experiment")
