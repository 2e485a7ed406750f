"""The paper's replication in one call, above evolution and the harness: evolve, test in simulation, run
each best individual on the (mock) robot, write the report.

- :mod:`replication.settings`: what a replication runs, its stages, the paper's robot figures;
- :mod:`replication.prepare`: the table sets, checked and written into ``OUT/<label>/tables/``;
- :mod:`replication.run`: the orchestration for one table set in one world (:func:`~replication.run.replicate`);
- :mod:`replication.robot`: the robot stage, every individual for several lives, several mock robots at once;
- :mod:`replication.markdown`: ``OUT/report.md`` from the results.

``khepera replicate`` (``make replicate``) is the command; docs/replication.md the method.
"""

from replication.markdown import machine_info, replicate_report
from replication.prepare import NamedTables, Preparation, prepare_replication
from replication.robot import RobotLife, RobotTest
from replication.run import NullReplicationObserver, ReplicationObserver, SetResult, replicate
from replication.settings import (
    DEFAULT_WORLDS,
    PAPER_ROBOT,
    STAGES,
    ReplicationError,
    ReplicationSettings,
    RobotServer,
    world_name,
)

__all__ = [
    "DEFAULT_WORLDS",
    "NamedTables",
    "NullReplicationObserver",
    "PAPER_ROBOT",
    "Preparation",
    "ReplicationError",
    "ReplicationObserver",
    "ReplicationSettings",
    "RobotServer",
    "RobotLife",
    "RobotTest",
    "STAGES",
    "SetResult",
    "machine_info",
    "prepare_replication",
    "replicate",
    "replicate_report",
    "world_name",
]
