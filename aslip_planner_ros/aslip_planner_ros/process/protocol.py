"""The messages between the planner's process and its solver process, typed.

Two pipes: the parent sends Run, Cancel and Promote; the child sends Progress while a
job runs, Done when it ends, and Alive every HEARTBEAT_S whatever it
does. A job's answer is a JobResult. All of them pickle (the spawn
context sends them through multiprocessing pipes).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..core.requests import ErrorCode

PREPARE, SOLVE = "prepare", "solve"  # the job kinds (child.prepare, child.solve)
HEARTBEAT_S = 0.1  # the child's Alive period [s] (steady clock)
PROGRESS_PERIOD_S = 0.05  # at most one Progress per this interval [s]


@dataclass(frozen=True)
class Run:
    """Parent -> child: run a job (kind: PREPARE or SOLVE; kwargs: that
    function's arguments). An urgent one (a request's own solve, which a
    robot waits for) runs before the jobs queued, and inside a running job
    that is not urgent, at its next checkpoint (process.child)."""

    job_id: int
    kind: str
    kwargs: dict
    urgent: bool = False


@dataclass(frozen=True)
class Cancel:
    """Parent -> child: stop this job (answered CANCELED, or with its plan
    when it was already done)."""

    job_id: int


@dataclass(frozen=True)
class Promote:
    """Parent -> child: a caller now waits for this job (a step prepared
    ahead that a request's prediction holds): queued, it runs next, as an
    urgent one does, and still gives way to urgent ones (the caller may stop
    waiting and send its own solve)."""

    job_id: int


@dataclass(frozen=True)
class Alive:
    """Child -> parent: the heartbeat."""


@dataclass(frozen=True)
class SolveProgress:
    """One IPOPT iteration of a running solve (the action's PlanFeedback
    fields; elapsed [s] since the job started)."""

    solves: int
    iteration: int
    objective: float
    constraint_violation: float
    elapsed: float


@dataclass(frozen=True)
class Progress:
    """Child -> parent: a running job's progress (throttled)."""

    job_id: int
    progress: SolveProgress


@dataclass(frozen=True)
class JobResult:
    """A job's answer. A plan (plan: Plan.to_dict()) with code SUCCESS, or a
    failure's code and reason (requests.ErrorCode) with the failed solve's
    stats (SolverStats fields) and, where a fallback was planned, that plan
    too (flagged in it). A warm-up's answer holds at most a warning, or the
    code and reason of a library it refused."""

    code: str = ErrorCode.SUCCESS
    reason: str = ""
    stats: dict = field(default_factory=dict)
    plan: dict | None = None
    warning: str = ""

    @property
    def failed(self) -> bool:
        return self.code != ErrorCode.SUCCESS


@dataclass(frozen=True)
class Done:
    """Child -> parent: a job ended."""

    job_id: int
    result: JobResult
