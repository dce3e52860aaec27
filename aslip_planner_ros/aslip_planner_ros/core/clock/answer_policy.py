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
  are the plans still held);
- the kept steps: every step solved ahead, the latest used first, at most
  KEPT. With one held set point at every apex (PlannerConfig.
  apex_hold_length) a solved step answers its apex after any plan, as often
  as the robot comes there: the step that holds a goal reached (start =
  goal) answers every later apex there without a solve, and a chain that
  would solve a step again takes the kept one instead. They answer a request
  that no step of the chain holds, and are interim answers beside the spares.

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
from .prediction import GOAL_MATCH, INTERIM_TOLERANCE, KEEP_FRACTION, Prediction, Tolerance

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
KEPT = 8  # solved steps kept for any later request (a few goals' holds and the steps between)
RESUBMITS = 1  # solves of a prepared step started again after a lost one (resubmit)
HOLDING = 2  # hold steps solved on beside the chain (drop: a goal's, the goal before's)
# Steps towards the goal asked for solved on beside the chain when a request
# off the prediction drops it (drop(goal=)): the first step into a new goal's
# region is often a cold solve of 0.3-0.9 s, longer than a step; stopped at
# every apex and started again from the next prediction, none was ever solved,
# the robot ran interim answers apex after apex until it fell.
ONWARD = 1
# A kept step whose start is this one's (to the goal match) is the same step:
# the step after a goal's hold step is that hold step again.
EXACT = Tolerance(height=GOAL_MATCH, speed=GOAL_MATCH)


@dataclass(eq=False)
class Prepared:
    """A step being solved ahead of its request, or solved (ready)."""

    prediction: Prediction
    key: tuple  # what the plan depends on besides start, leg state and goal
    future: object  # the solve's future
    ready: tuple | None = None  # (plan, ...what the owner built for it) once solved
    solves: int = 1  # solves started for it (resubmit: one more where one was lost)


def _holds_its_goal(prep: Prepared) -> bool:
    """Whether prep is a goal's hold step: its start is its goal."""
    p = prep.prediction
    return all(abs(a - b) <= GOAL_MATCH for a, b in zip(p.start, p.goal))


def _goes_to(prep: Prepared, goal) -> bool:
    """Whether prep is a step towards goal (None: no goal, False)."""
    if goal is None:
        return False
    return all(abs(a - b) <= GOAL_MATCH for a, b in zip(prep.prediction.goal, goal))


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
    def __init__(self, submit, cancel, on_done, key_of, spares: int = SPARES, kept: int = KEPT):
        self._submit, self._cancel, self._on_done = submit, cancel, on_done
        self.key_of = key_of
        self.chain: list[Prepared] = []
        self.standby: Prepared | None = None
        self.spares: list[Prepared] = []
        self.kept: list[Prepared] = []
        self.holding: list[Prepared] = []  # hold steps being solved (prepare_hold)
        self.onward: list[Prepared] = []  # steps towards the goal being solved (drop)
        self._spare_count, self._kept_count = spares, kept
        self.answers = 0  # plans answered so far
        self._chain_for = 0  # the answer the chain has been set up after
        self._published: tuple | None = None  # (step, answer) published last

    # -- a request ------------------------------------------------------------
    def candidate(self, start, leg, goal, tol: Tolerance, context=None) -> Prepared | None:
        """The prepared step to try first for a request from start and leg
        towards goal: the chain's first; the stand-by where that one is not
        solved yet and the stand-by may answer the request; else a kept step
        of context's key that may (solved: no wait); else the chain's first
        (which the owner awaits where it may answer)."""
        first = self.chain[0] if self.chain else None
        standby = self.standby
        holds = first is not None and first.prediction.holds(start, leg, goal, tol)
        if holds and first.future.done():
            return first
        if standby is not None and (first is None or not first.future.done()):
            if standby.prediction.holds(start, leg, goal, tol):
                return standby
        if context is not None:
            kept = self.kept_for(context, start, leg, goal, tol)
            if kept is not None:  # solved: answered now, not after the chain's solve
                return kept
        return first

    def take(self, prep: Prepared) -> None:
        """prep answers its request: the spares are obsolete (a branch left),
        and so is the other preparation of the same step, if any; a kept step
        not in the chain leaves the chain behind (made for another apex)."""
        self.spares = []
        self._keep_solved()  # prep too: it may answer a later apex again
        self._use(prep)
        if prep is self.standby or all(p is not prep for p in self.chain):
            self.drop(prep.key)
        else:
            self.chain.remove(prep)
            self.standby = None

    def kept_for(self, context, start, leg, goal, tol: Tolerance) -> Prepared | None:
        """A kept step of context's key that may answer a request from start
        and leg towards goal (within tol), the nearest start first; or None."""
        self._keep_solved()
        key, best, far = self.key_of(context), None, float("inf")
        for prep in self.kept:
            if prep.key == key and prep.prediction.holds(start, leg, goal, tol):
                dh, dv, _, _ = prep.prediction.errors(start, leg)
                off = abs(dh) / max(tol.height, 1e-12) + abs(dv) / max(tol.speed, 1e-12)
                if off < far:
                    best, far = prep, off
        return best

    def branch(self, context, start, leg, tol: Tolerance, goal=None) -> Prepared | None:
        """No prepared step answers the request (start, leg, towards goal): the
        solved steps held become the spares and the chain is dropped. The
        interim answer for the request if its own plan is not ready in time
        (interim_for), or None."""
        self.spares = self.solved_steps()
        interim = self.interim_for(context, start, leg, tol, goal)
        self.drop(self.key_of(context), goal)
        return interim

    def solved_steps(self) -> list:
        """The solved steps held (the chain, its stand-by, the spares kept
        before), each once, at most the spare count."""
        held = []
        for prep in (*self.chain, self.standby, *self.spares):
            if prep is not None and prep.ready is not None and all(p is not prep for p in held):
                held.append(prep)
        return held[: self._spare_count]

    def interim_for(self, context, start, leg, tol: Tolerance, goal=None) -> Prepared | None:
        """The interim answer for a request from start and leg (towards goal;
        None: any): of the spares and the kept steps of context's key from
        whose start the request's is within interim_tolerance(tol) (each
        towards its own goal), the best by interim_rank; or None."""
        wide, key = interim_tolerance(tol), self.key_of(context)
        self._keep_solved()
        best, best_rank = None, None
        for prep in (*self.spares, *self.kept):
            if prep.key == key and prep.prediction.holds(start, leg, prep.prediction.goal, wide):
                rank = self.interim_rank(context, prep, start, leg, tol, goal)
                if best_rank is None or rank < best_rank:
                    best, best_rank = prep, rank
        return best

    def interim_rank(self, context, prep: Prepared, start, leg, tol: Tolerance, goal) -> tuple:
        """How good prep is as the interim answer for a request from start and
        leg towards goal, lowest best: first a step that continues (where it
        leads, the solved steps held go on: an interim answer that leads
        where they do not leaves the next apex one step's time for a solve,
        and a busy machine may not have it); then one whose start is
        the request's within tol (as good a start as a prepared step's); then
        the goal nearest the request's (progress towards it); then the
        nearest start (the start error an open-loop step passes on)."""
        p = prep.prediction
        dh, dv, _, _ = p.errors(start, leg)
        off = abs(dh) / max(tol.height, 1e-12) + abs(dv) / max(tol.speed, 1e-12)
        to_goal = 0.0 if goal is None else sum(abs(a - b) for a, b in zip(p.goal, goal))
        leads_on = self.continues(context, prep.ready[0], tol)
        return (not leads_on, off > 1.0, to_goal, off)

    def steps_from(self, context, start, leg, tol: Tolerance) -> list:
        """The solved steps of context's key a robot may run from start and
        leg (their starts within interim_tolerance(tol)), towards any goal:
        the chain's, the stand-by, the spares, the kept steps."""
        wide = interim_tolerance(tol)
        return [
            p
            for p in self._held(context)
            if p.prediction.holds(start, leg, p.prediction.goal, wide)
        ]

    def continues(self, context, plan, tol: Tolerance, _seen=None) -> bool:
        """Whether a robot that runs plan can go on from where it arrives for
        as long as it runs, on the solved steps held: plan holds its own goal
        (a hold step, which it may run again and again), or a held step from
        plan's goal (steps_from: within the interim tolerance, which also
        covers the start error a run from another apex passes on, so no
        simulation is needed on an answer's path) itself continues, or leads
        back to a step on the way there (a loop of solved steps). A step
        whose next apex has only steps that lead where nothing is solved
        does not continue: the robot would get there with one step's time
        for a solve, and a busy machine may not have it. A plan whose next
        leg state is not known (no apex hold, not robust) is not judged:
        True."""
        nxt = Prediction.of(plan, plan.goal)
        if nxt is None:
            return True
        sp = plan.setpoint
        own = Prediction(tuple(plan.start), (sp.r0_start, sp.dr0_start), tuple(plan.goal))
        if own.holds(nxt.start, nxt.leg, own.goal, interim_tolerance(tol)):
            return True
        # Depth first over the held steps; one met again on the way is a loop.
        seen = {} if _seen is None else _seen  # id(step) -> True: on the way, False: leads nowhere
        for prep in self.steps_from(context, nxt.start, nxt.leg, tol):
            if id(prep) in seen:
                if seen[id(prep)]:
                    return True
                continue
            seen[id(prep)] = True
            if self.continues(context, prep.ready[0], tol, seen):
                return True
            seen[id(prep)] = False
        return False

    def safe_from(self, context, start, leg, tol: Tolerance) -> bool:
        """Whether a held step from start and leg (within the interim
        tolerance) continues."""
        steps = self.steps_from(context, start, leg, tol)
        return any(self.continues(context, p.ready[0], tol) for p in steps)

    def hold_instead(self, context, plan, apex, leg, tol: Tolerance, exclude=None):
        """Where plan does not continue (a goal change whose next steps are
        still being solved, on a busy machine): a
        solved step that may answer a request from apex and leg as a prepared
        step does (within tol, not the interim tolerance: it stands in for a
        plan, not for none) and does continue (a goal's hold step, which the
        robot may run again and again), to answer in its place until the steps
        after plan are solved too. None where plan continues or no such step
        is held."""
        if self.continues(context, plan, tol):
            return None
        return self.hold_from(context, apex, leg, tol, exclude)

    def hold_from(self, context, apex, leg, tol: Tolerance, exclude=None) -> Prepared | None:
        """A solved step of context's key that may answer a request from apex
        and leg (within tol) and continues (hold_instead), or None."""
        for prep in self._held(context):
            if prep is not exclude and prep.prediction.holds(apex, leg, prep.prediction.goal, tol):
                if self.continues(context, prep.ready[0], tol):
                    return prep
        return None

    def _held(self, context) -> list:
        """Every solved step of context's key held (the chain's, the
        stand-by, the spares, the kept steps), each once."""
        key, held = self.key_of(context), []
        self._keep_solved()
        for prep in (*self.chain, self.standby, *self.spares, *self.kept):
            if prep is not None and prep.ready is not None and prep.key == key:
                if all(p is not prep for p in held):
                    held.append(prep)
        return held

    def keep(self, prep: Prepared) -> None:
        """Keep a step solved for a request (not ahead of it) as a kept step."""
        if prep.ready is not None and all(p is not prep for p in self.kept):
            self.kept.insert(0, prep)
            del self.kept[self._kept_count :]

    def take_interim(self, prep: Prepared) -> None:
        """prep answers a request as its interim plan: a spare once, and kept
        at the front of the kept steps (a spare may have left them), so that
        it answers the next apex too where that is near its start again (a
        hold step run again while nothing else is solved)."""
        self.spares = [p for p in self.spares if p is not prep]
        self.keep(prep)
        self._use(prep)

    def planned(self) -> None:
        """A plan of the request's own answers it: the spares are obsolete."""
        self.spares = []

    # -- preparation ----------------------------------------------------------
    def answered(self) -> int:
        """Count an answer; its number (the chain is set up after the latest)."""
        self.answers += 1
        return self.answers

    def after_answer(
        self, answer_no: int, context, prediction, tol: Tolerance, ahead: int, hold=None
    ) -> None:
        """Set up the chain after answer answer_no, whose plan predicts the
        next step (prediction, None: nothing to prepare), and with hold (the
        prediction of the step that holds the plan's goal) where the next
        step goes elsewhere, that step first where nothing solved starts at
        the next apex (prepare_hold): the stand-in there. A step already
        prepared for it is kept while it is still being solved (it is further
        on than a new solve) or starts within KEEP_FRACTION of tol of the
        prediction, and the chain extended up to ahead steps; a solved one
        that drifted is prepared again from the better prediction and kept on
        stand-by for the request; otherwise the step is prepared afresh."""
        self._chain_for = answer_no
        self._keep_solved()
        if hold is not None and prediction is not None:
            if any(abs(a - b) > GOAL_MATCH for a, b in zip(hold.goal, prediction.goal)):
                self.prepare_hold(context, hold, tol)
        chain, key = self.chain, self.key_of(context)
        if prediction is not None and chain and chain[0].key == key:
            first = chain[0]
            start, leg, goal = prediction.start, prediction.leg, prediction.goal
            if first.prediction.holds(start, leg, goal, tol):
                close = tol.scaled(KEEP_FRACTION)
                if not first.future.done() or first.prediction.holds(start, leg, goal, close):
                    self.extend(context, ahead, tol)
                    return
                if self._reuse(context, prediction, tol, ahead):
                    return
                self.prepare(context, prediction)
                self.standby = first if first.ready is not None else None
                return
        if not self._reuse(context, prediction, tol, ahead):
            self.prepare(context, prediction)

    def goal_changed(self, context, goal) -> bool:
        """A new goal (not while a request is served): the chain's first step,
        made towards another goal, is prepared again towards this one, the
        solved one kept on stand-by as the interim answer. Whether it was."""
        self._stop_onward(goal)
        if not self.chain:
            return False
        first = self.chain[0]
        if tuple(goal) == tuple(first.prediction.goal):
            return False
        self._keep_solved()
        prediction = replace(first.prediction, goal=tuple(goal))
        kept = self._kept_close(context, prediction, None)
        if kept is not None:  # a goal met before: its step from here is at hand
            self.drop(self.key_of(context))
            self.chain.append(kept)
            return True
        self.prepare(context, prediction)
        if first.ready is not None:
            self.standby = first
        return True

    def prepare(self, context, prediction) -> None:
        """Solve the step prediction describes, in place of the chain."""
        self.drop(self.key_of(context))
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

    def prepare_hold(self, context, prediction, tol: Tolerance) -> Prepared | None:
        """Solve the hold step prediction describes (from the apex an answered
        plan leads to, towards that apex: Prediction.of(plan, plan.goal))
        where no solved step starts there (within interim_tolerance(tol)) and
        none is being solved: the interim answer at that apex should the step
        asked for not be solved by then (a goal changed at every apex, a busy
        machine). Owner's first job, so before the chain's step; kept once
        solved (settle). The step, or None where none is needed."""
        if prediction is None or self.safe_from(context, prediction.start, prediction.leg, tol):
            return None
        wide = interim_tolerance(tol)
        start, leg, goal = prediction.start, prediction.leg, prediction.goal
        if any(p.prediction.holds(start, leg, goal, wide) for p in self.holding):
            return None
        future = self._submit(context, prediction)
        if future is None:
            return None
        prep = Prepared(prediction, self.key_of(context), future)
        self.holding.append(prep)
        future.add_done_callback(lambda f: self._on_done(prep, context, f))
        return prep

    def settle(self, prep: Prepared) -> None:
        """(The owner, once prep's solve ended.) A hold step (prepare_hold)
        or a step towards the goal solved on (drop) leaves the steps being
        solved, and is kept where it was solved."""
        for name in ("holding", "onward"):
            solving = getattr(self, name)
            if any(p is prep for p in solving):
                setattr(self, name, [p for p in solving if p is not prep])
                self.keep(prep)

    def resubmit(self, prep: Prepared, context) -> bool:
        """Solve prep's step again where its solve was lost without an answer
        (the solver process died: a warm reserve takes it), once: a solve
        that kills its process twice is not sent a third time. Whether it was
        sent."""
        if prep.ready is not None or prep.solves > RESUBMITS or not self.holds(prep):
            return False
        future = self._submit(context, prep.prediction)
        if future is None:
            return False
        prep.future, prep.solves = future, prep.solves + 1
        future.add_done_callback(lambda f: self._on_done(prep, context, f))
        return True

    def extend(self, context, ahead: int, tol: Tolerance | None = None) -> Prepared | None:
        """Prepare the step after the chain's last, once that one is solved, up
        to ahead steps: a slow solve (a new pair of apexes, a busy machine)
        then has more than one step's time. With tol, a full chain whose last
        step does not continue gets the step that holds that one's goal
        (prepare_hold): without it no step of the chain continues, and
        hold_instead would keep the robot where it is."""
        chain = self.chain
        if not chain:
            return None
        last = chain[-1]
        if last.ready is None or last.key != self.key_of(context):
            return None
        if len(chain) >= ahead:
            if tol is not None and not self.continues(context, last.ready[0], tol):
                plan = last.ready[0]
                self.prepare_hold(context, Prediction.of(plan, plan.goal), tol)
            return None
        prediction = Prediction.of(last.ready[0], last.prediction.goal)
        if prediction is None:
            return None
        kept = self._kept_close(context, prediction, None)
        if kept is not None:  # solved before (a goal's hold step follows itself)
            if all(p is not kept for p in chain):
                chain.append(kept)
                return kept
            return None
        return self.submit(context, prediction)

    def holds(self, prep: Prepared) -> bool:
        """Whether prep is still one of the chain's steps (once solved, the
        owner then extends the chain and publishes)."""
        return any(p is prep for p in self.chain)

    def drop(self, key=None, goal=None) -> None:
        """Drop the chain and the stand-by (the solved ones stay kept); steps
        still being solved are stopped, but for a goal's hold step (start =
        goal) of key (the settings in force; None: none), which goes on as a
        hold step (prepare_hold, at most HOLDING): the stand-in at that goal
        whatever comes next; and, with goal (the goal still asked for), the
        first step towards it (at most ONWARD), whose solution and
        factorisation then serve the next requests near its start, by chord
        steps, where a new solve of it would be stopped again at the next
        apex. (With estimate noise
        every request missed its prediction and dropped the chain, the hold
        step in it was stopped twice, and after a goal change whose step took
        0.85 s of IPOPT the robot had nothing to run.)"""
        self._keep_solved()
        self.standby = None
        if goal is not None:
            self._stop_onward(goal)
        chain, self.chain = self.chain, []
        for prep in chain:
            if prep.future.done():
                continue
            if prep.key == key and _holds_its_goal(prep) and len(self.holding) < HOLDING:
                self.holding.append(prep)
            elif prep.key == key and _goes_to(prep, goal) and len(self.onward) < ONWARD:
                self.onward.append(prep)
            else:
                self._cancel(prep.future)

    def _stop_onward(self, goal) -> None:
        """Stop the steps solved on towards a goal other than goal."""
        for prep in self.onward:
            if not _goes_to(prep, goal):
                self._cancel(prep.future)
        self.onward = [p for p in self.onward if _goes_to(p, goal)]

    def forget(self) -> None:
        """Drop everything held, the kept steps too (the owner's solver and
        settings are gone)."""
        self.drop()
        solving = (*self.holding, *self.onward)
        self.spares, self.kept, self.holding, self.onward = [], [], [], []
        for prep in solving:
            if not prep.future.done():
                self._cancel(prep.future)

    # -- the kept steps ---------------------------------------------------------
    def _keep_solved(self) -> None:
        """Keep the solved steps of the chain and the stand-by (the latest
        first), at most the kept count (the least recently used go)."""
        for prep in (self.standby, *reversed(self.chain)):
            solved = prep is not None and prep.ready is not None
            if solved and all(p is not prep for p in self.kept):
                self.kept.insert(0, prep)
        del self.kept[self._kept_count :]

    def _use(self, prep: Prepared) -> None:
        """A kept step answered: it moves to the front (kept longest)."""
        if any(p is prep for p in self.kept):
            self.kept = [prep, *(p for p in self.kept if p is not prep)]

    def _kept_close(self, context, prediction, tol: Tolerance | None) -> Prepared | None:
        """A kept step of context's key for prediction's step whose start is
        within KEEP_FRACTION of tol of the predicted one (tol None: the same
        start, to GOAL_MATCH), or None."""
        if prediction is None:
            return None
        self._keep_solved()
        key = self.key_of(context)
        close = tol.scaled(KEEP_FRACTION) if tol is not None else EXACT
        for prep in self.kept:
            if prep.key == key and prep.prediction.holds(
                prediction.start, prediction.leg, prediction.goal, close
            ):
                return prep
        return None

    def _reuse(self, context, prediction, tol: Tolerance, ahead: int) -> bool:
        """Set the chain to a kept step for prediction (close to it: within
        KEEP_FRACTION of tol) in place of a new solve, and extend it. Whether
        one was."""
        kept = self._kept_close(context, prediction, tol)
        if kept is None:
            return False
        self.drop(self.key_of(context))
        self.chain.append(kept)
        self.extend(context, ahead, tol)
        return True

    # -- what a robot with no answer runs --------------------------------------
    def to_publish(self, context, tol: Tolerance | None = None) -> Prepared | None:
        """The solved step a robot with no answer at its next apex runs (the
        chain's first, or the stand-by while that one is not solved; with
        tol, a held step in its place where it leads where nothing is solved
        yet, as hold_instead answers), once each, only once the chain is set
        up after the latest answer; None: nothing new."""
        if self._chain_for != self.answers:
            return None
        chain = self.chain
        prep = chain[0] if chain and chain[0].ready is not None else None
        if prep is None and chain and self.standby is not None:
            prep = self.standby if self.standby.ready is not None else None
        if prep is None and chain and tol is not None:
            # Nothing for the next apex solved yet (a busy machine): a held
            # step from there that continues, at once, rather than nothing.
            p = chain[0].prediction
            prep = self.hold_from(context, p.start, p.leg, tol)
        if prep is None or prep.key != self.key_of(context):
            return None
        if tol is not None:
            p = prep.prediction
            hold = self.hold_instead(context, prep.ready[0], p.start, p.leg, tol, exclude=prep)
            prep = hold or prep
        # A kept step may follow answer after answer: once per answer.
        if self._published is not None and self._published[0] is prep:
            if self._published[1] == self.answers:
                return None
        self._published = (prep, self.answers)
        return prep
