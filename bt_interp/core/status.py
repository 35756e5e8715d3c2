"""Node statuses, with BehaviorTree.CPP's names."""

from __future__ import annotations

from enum import Enum


class Status(Enum):
    """The result of ticking a node (BT.CPP's `NodeStatus`)."""

    IDLE = "IDLE"
    RUNNING = "RUNNING"
    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"
    SKIPPED = "SKIPPED"

    # Members are singletons compared by identity: an identity hash keeps dict lookups keyed
    # by Status (the result table of every plugin call) in C instead of Enum's Python __hash__.
    __hash__ = object.__hash__

    @property
    def completed(self) -> bool:
        """SUCCESS or FAILURE (BT.CPP's `isStatusCompleted`)."""
        return self is Status.SUCCESS or self is Status.FAILURE

    @property
    def active(self) -> bool:
        """Neither IDLE nor SKIPPED (BT.CPP's `isStatusActive`)."""
        return self is not Status.IDLE and self is not Status.SKIPPED

    def __str__(self) -> str:
        return self.value


IDLE = Status.IDLE
RUNNING = Status.RUNNING
SUCCESS = Status.SUCCESS
FAILURE = Status.FAILURE
SKIPPED = Status.SKIPPED

__all__ = ["Status", "IDLE", "RUNNING", "SUCCESS", "FAILURE", "SKIPPED"]
