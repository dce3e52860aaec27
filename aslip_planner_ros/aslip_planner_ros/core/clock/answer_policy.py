"""Which plan answers a request, and which steps are solved ahead of it (no ROS).

The planner node decodes a request, asks its AnswerPolicy what may answer
it, awaits what it is told to, and encodes the answer. The policy holds

- the chain: steps prepared a step ahead (prepare_next), the next request's
  first, each one after the first starting where the one before predicts;
- the stand-by: a solved step kept for its request while that step is
  prepared again (a new goal, a prediction that drifted);
- the spares: the solved steps of a chain a request missed, kept as its and
  the next requests' interim answers until a plan is answered again (after
  a solver process crash, its replacement warms up for seconds, and these
  are the plans still held).

The owner solves steps: submit(context, prediction) starts one and returns
a future (concurrent.futures-like: done(), add_done_callback) or None, and
cancel(future) stops one; on_done(prep, context, future) hears of each end
(on the future's thread), where the owner sets prep.ready to the solved
plan and what it built for it, before anything that awaits the future
resumes. context is the
owner's (the node's settings), passed through; key_of(context) is what a
plan depends on besides its start, leg state and goal. Nothing here blocks
or reads a clock: waits and deadlines are the owner's, given as numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..requests import ErrorCode
from .prediction import INTERIM_TOLERANCE, KEEP_FRACTION, Prediction, Tolerance

# Answers to a request after which a solved step prepared a step ahead is
# answered instead (source interim): no plan for the request in time, or none
# at all; the prepared step is robust, and safe from a start within
# INTERIM_TOLERANCE of its own (its leg state as the prediction tolerance says).
INTERIM_CODES = (
    ErrorCode.TIMEOUT,
    ErrorCode.INFEASIBLE,
    ErrorCode.NOT_CONVERGED,
    ErrorCode.INTERNAL,
)
SPARES = 4  # solved steps kept for interim answers (a chain of prepare_ahead 3, a stand-by)


@dataclass(eq=False)
class Prepared:
    """A step being solved ahead of its request, or solved (ready)."""

    prediction: Prediction
    key: tuple  # what the plan depends on besides start, leg state and goal
    future: object  # the solve's future
    ready: tuple | None = None  # (plan, ...what the owner built for it) once solved


def interim_tolerance(tol: Tolerance) -> Tolerance:
    """How far from its start a solved step may answer a request that has no
    plan of its own in time: INTERIM_TOLERANCE for the apex (at least tol),
    the leg state as tol."""
    return replace(
        tol,
        height=max(tol.height, INTERIM_TOLERANCE.height),
        speed=max(tol.speed, INTERIM_TOLERANCE.speed),
    )


def budget_left(budget: float | None, waited: float, least: float) -> tuple:
    """(what a request's budget [s] has left after waiting waited [s] for a
    prepared step, at least least; whether the wait took it) (budget None:
    no budget, nothing taken)."""
    if budget is None:
        return None, False
    left = budget - waited
    return max(left, least), left < least


class AnswerPolicy:
    def __init__(self, submit, cancel, on_done, key_of, spares: int = SPARES):
        self._submit, self._cancel, self._on_done = submit, cancel, on_done
        self.key_of = key_of
        self.chain: list[Prepared] = []
        self.standby: Prepared | None = None
        self.spares: list[Prepared] = []
        self._spare_count = spares
        self.answers = 0  # plans answered so far
        self._chain_for = 0  # the answer the chain has been set up after
        self._published: Prepared | None = None

    # -- a request ------------------------------------------------------------
    def candidate(self, start, leg, goal, tol: Tolerance) -> Prepared | None:
        """The prepared step to try first for a request from start and leg
        towards goal: the chain's first, or the stand-by where that one is not
        solved yet and the stand-by may answer the request."""
        first = self.chain[0] if self.chain else None
        standby = self.standby
        if standby is not None and (first is None or not first.future.done()):
            if standby.prediction.holds(start, leg, goal, tol):
                return standby
        return first

    def take(self, prep: Prepared) -> None:
        """prep answers its request: the spares are obsolete (a branch left),
        and so is the other preparation of the same step, if any."""
        self.spares = []
        if prep is self.standby:
            self.drop()
        else:
            self.chain.remove(prep)
            self.standby = None

    def branch(self, context, start, leg, tol: Tolerance) -> Prepared | None:
        """No prepared step answers the request (start, leg): the solved steps
        held become the spares and the chain is dropped. The interim answer
        for the request if its own plan is not ready in time: a spare of
        context's key from whose start the request's is within
        interim_tolerance(tol), or None."""
        self.spares = self.solved_steps()
        interim = self.interim_for(context, start, leg, tol)
        self.drop()
        return interim

    def solved_steps(self) -> list:
        """The solved steps held (the chain, its stand-by, the spares kept
        before), each once, at most the spare count."""
        held = []
        for prep in (*self.chain, self.standby, *self.spares):
            if prep is not None and prep.ready is not None and all(p is not prep for p in held):
                held.append(prep)
        return held[: self._spare_count]

    def interim_for(self, context, start, leg, tol: Tolerance) -> Prepared | None:
        wide, key = interim_tolerance(tol), self.key_of(context)
        for prep in self.spares:
            if prep.key == key and prep.prediction.holds(start, leg, prep.prediction.goal, wide):
                return prep
        return None

    def take_interim(self, prep: Prepared) -> None:
        """prep answers a request as its interim plan (once)."""
        self.spares = [p for p in self.spares if p is not prep]

    def planned(self) -> None:
        """A plan of the request's own answers it: the spares are obsolete."""
        self.spares = []

    # -- preparation ----------------------------------------------------------
    def answered(self) -> int:
        """Count an answer; its number (the chain is set up after the latest)."""
        self.answers += 1
        return self.answers

    def after_answer(self, answer_no: int, context, prediction, tol: Tolerance, ahead: int) -> None:
        """Set up the chain after answer answer_no, whose plan predicts the
        next step (prediction, None: nothing to prepare): a step already
        prepared for it is kept while it is still being solved (it is further
        on than a new solve) or starts within KEEP_FRACTION of tol of the
        prediction, and the chain extended up to ahead steps; a solved one
        that drifted is prepared again from the better prediction and kept on
        stand-by for the request; otherwise the step is prepared afresh."""
        self._chain_for = answer_no
        chain, key = self.chain, self.key_of(context)
        if prediction is not None and chain and chain[0].key == key:
            first = chain[0]
            start, leg, goal = prediction.start, prediction.leg, prediction.goal
            if first.prediction.holds(start, leg, goal, tol):
                close = tol.scaled(KEEP_FRACTION)
                if not first.future.done() or first.prediction.holds(start, leg, goal, close):
                    self.extend(context, ahead)
                    return
                self.prepare(context, prediction)
                self.standby = first if first.ready is not None else None
                return
        self.prepare(context, prediction)

    def goal_changed(self, context, goal) -> bool:
        """A new goal (not while a request is served): the chain's first step,
        made towards another goal, is prepared again towards this one, the
        solved one kept on stand-by as the interim answer. Whether it was."""
        if not self.chain:
            return False
        first = self.chain[0]
        if tuple(goal) == tuple(first.prediction.goal):
            return False
        self.prepare(context, replace(first.prediction, goal=tuple(goal)))
        if first.ready is not None:
            self.standby = first
        return True

    def prepare(self, context, prediction) -> None:
        """Solve the step prediction describes, in place of the chain."""
        self.drop()
        self.submit(context, prediction)

    def submit(self, context, prediction) -> Prepared | None:
        """Start solving the step prediction describes, after the chain's last."""
        if prediction is None:
            return None
        future = self._submit(context, prediction)
        if future is None:
            return None
        prep = Prepared(prediction, self.key_of(context), future)
        future.add_done_callback(lambda f: self._on_done(prep, context, f))
        self.chain.append(prep)
        return prep

    def extend(self, context, ahead: int) -> Prepared | None:
        """Prepare the step after the chain's last, once that one is solved, up
        to ahead steps: a slow solve (a new pair of apexes, a busy machine)
        then has more than one step's time."""
        chain = self.chain
        if not chain or len(chain) >= ahead:
            return None
        last = chain[-1]
        if last.ready is None or last.key != self.key_of(context):
            return None
        return self.submit(context, Prediction.of(last.ready[0], last.prediction.goal))

    def holds(self, prep: Prepared) -> bool:
        """Whether prep is still one of the chain's steps (once solved, the
        owner then extends the chain and publishes)."""
        return any(p is prep for p in self.chain)

    def drop(self) -> None:
        """Drop the chain and the stand-by; steps still being solved are stopped."""
        self.standby = None
        chain, self.chain = self.chain, []
        for prep in chain:
            if not prep.future.done():
                self._cancel(prep.future)

    # -- what a robot with no answer runs --------------------------------------
    def to_publish(self, context) -> Prepared | None:
        """The solved step a robot with no answer at its next apex runs (the
        chain's first, or the stand-by while that one is not solved), once
        each, only once the chain is set up after the latest answer; None:
        nothing new."""
        if self._chain_for != self.answers:
            return None
        chain = self.chain
        prep = chain[0] if chain and chain[0].ready is not None else None
        if prep is None and chain and self.standby is not None:
            prep = self.standby if self.standby.ready is not None else None
        if prep is None or prep is self._published or prep.key != self.key_of(context):
            return None
        self._published = prep
        return prep
