"""The answer policy without ROS (core.clock.answer_policy): which prepared
step answers a request, what is kept on stand-by and as spares, when the
chain is extended or prepared again, and what a robot with no answer runs.
Solves are futures the test completes by hand, as the solver process would."""

from __future__ import annotations

from concurrent.futures import Future
from types import SimpleNamespace

import pytest

from aslip_planner_ros.core.clock.answer_policy import (
    HOLDING,
    INTERIM_CODES,
    ONWARD,
    SPARES,
    AnswerPolicy,
    budget_left,
    interim_tolerance,
)
from aslip_planner_ros.core.clock.prediction import INTERIM_TOLERANCE, Prediction, Tolerance
from aslip_planner_ros.core.requests import ErrorCode

LEG = (0.9, 0.0)
GOAL = (1.1, 1.0)
TOL = Tolerance()


class Owner:
    """What the node gives the policy: solves it can complete by hand."""

    def __init__(self, key=("settings",)):
        self.key = key
        self.submitted, self.cancelled, self.done = [], [], []
        self.refuse = False

    def submit(self, context, prediction):
        if self.refuse:
            return None
        future = Future()
        self.submitted.append((prediction, future))
        return future

    def cancel(self, future):
        self.cancelled.append(future)
        future.cancel()

    def on_done(self, prep, context, future):
        self.done.append(prep)
        if not future.cancelled() and future.exception() is None:
            prep.ready = (future.result(), "messages")

    def policy(self) -> AnswerPolicy:
        return AnswerPolicy(self.submit, self.cancel, self.on_done, key_of=lambda c: c)


def predicted(start=GOAL, goal=GOAL, leg=LEG) -> Prediction:
    return Prediction(tuple(start), tuple(leg), tuple(goal))


def plan_to(goal=GOAL, leg=LEG, start=None):
    """What Prediction.of and the policy read of a robust plan with the apex
    hold, from start (None: the goal, a hold step) and leg."""
    setpoint = SimpleNamespace(held_leg=leg, r0_start=leg[0], dr0_start=leg[1])
    start = tuple(start or goal)
    return SimpleNamespace(goal=tuple(goal), start=start, robust=True, setpoint=setpoint)


def solve(prep, plan=None):
    p = prep.prediction
    prep.future.set_result(plan or plan_to(p.goal, start=p.start))


@pytest.fixture
def owner():
    return Owner()


def test_a_request_that_meets_the_prediction_gets_the_prepared_step_once(owner):
    policy = owner.policy()
    policy.after_answer(policy.answered(), owner.key, predicted(), TOL, ahead=1)
    (prep,) = policy.chain
    assert owner.submitted[0][0] == prep.prediction
    # Within the prediction tolerance: this step; off it (or another goal,
    # another leg state): still the candidate, which the owner checks.
    assert policy.candidate((1.1 + 0.004, 1.0), LEG, GOAL, TOL) is prep
    assert not prep.prediction.holds((1.1 + 0.006, 1.0), LEG, GOAL, TOL)
    assert not prep.prediction.holds(GOAL, (0.9 + 1e-5, 0.0), GOAL, TOL)
    solve(prep)
    assert prep.ready[1] == "messages" and owner.done == [prep]
    policy.take(prep)
    assert policy.chain == [] and policy.standby is None and policy.spares == []


def test_a_kept_step_is_extended_and_a_drifting_one_prepared_again_on_stand_by(owner):
    policy = owner.policy()
    s = (1.05, 1.0)  # a step that changes the apex: the one after it is another
    policy.after_answer(policy.answered(), owner.key, predicted(s), TOL, ahead=2)
    first = policy.chain[0]
    # Still being solved: kept (a new solve would be further behind); nothing
    # to extend from until it is solved.
    policy.after_answer(policy.answered(), owner.key, predicted((s[0] + 0.004, 1.0)), TOL, 2)
    assert policy.chain == [first] and not owner.cancelled
    solve(first)
    # Solved and close (within KEEP_FRACTION of the tolerance): kept, and the
    # step after it prepared from where its plan ends, up to ahead steps.
    policy.after_answer(policy.answered(), owner.key, predicted((s[0] + 0.001, 1.0)), TOL, 2)
    assert policy.chain[0] is first and len(policy.chain) == 2
    assert policy.chain[1].prediction == predicted(GOAL)
    assert policy.extend(owner.key, 2) is None  # two already
    policy.chain.pop()
    # Solved but drifting (within the tolerance, beyond KEEP_FRACTION): a new
    # solve from the better prediction, the solved one on stand-by.
    drift = predicted((s[0] + 0.004, 1.0))
    policy.after_answer(policy.answered(), owner.key, drift, TOL, 1)
    again = policy.chain[0]
    assert again is not first and again.prediction == drift and policy.standby is first
    # The stand-by answers while the new one is unsolved, if it holds...
    assert policy.candidate((s[0] + 0.004, 1.0), LEG, GOAL, TOL) is first
    # ...and the new one once it is solved.
    solve(again)
    assert policy.candidate((s[0] + 0.004, 1.0), LEG, GOAL, TOL) is again
    # Taking the stand-by drops the other preparation of the same step.
    policy.take(first)
    assert policy.chain == [] and policy.standby is None


def test_a_goals_hold_step_answers_every_later_apex_there_without_a_solve(owner):
    """With one held leg state at every apex, the step that holds a goal
    reached (start = goal) is its own next step: solved once, it answers the
    robot's apex there step after step, and is what the robot runs with no
    answer after each of them."""
    policy = owner.policy()
    policy.after_answer(policy.answered(), owner.key, predicted(GOAL), TOL, ahead=2)
    (hold,) = policy.chain
    solve(hold)
    assert policy.extend(owner.key, 2) is None  # the step after it is itself
    for k in range(4):
        near = (GOAL[0] + 0.001 * (-1) ** k, GOAL[1])
        assert policy.candidate(near, LEG, GOAL, TOL, owner.key) is hold
        policy.take(hold)
        # The next apex, predicted a little off the goal (within
        # KEEP_FRACTION of the tolerance): the kept step again, no solve.
        drift = predicted((GOAL[0] + 0.0005, GOAL[1]))
        policy.after_answer(policy.answered(), owner.key, drift, TOL, 2)
        assert policy.chain == [hold]
        assert policy.to_publish(owner.key) is hold  # once per answer
        assert policy.to_publish(owner.key) is None
    assert len(owner.submitted) == 1 and policy.kept == [hold]
    # Other settings do not take it (the chain's first, the owner checks), nor
    # does a request off its start beyond the tolerance or with another leg.
    policy.take(hold)
    assert policy.candidate(GOAL, LEG, GOAL, TOL, ("other",)) is None
    assert policy.candidate((GOAL[0] + 0.01, GOAL[1]), LEG, GOAL, TOL, owner.key) is None
    assert policy.candidate(GOAL, (0.8, 0.0), GOAL, TOL, owner.key) is None


def test_a_kept_step_is_the_interim_answer_at_every_apex_until_a_plan_comes(owner):
    """A new goal in each request whose own plan is not ready in time: the
    goal's hold step answers each of those apexes (the robot holds the old
    goal), kept after each use; the chain is prepared towards the new goal."""
    policy = owner.policy()
    policy.after_answer(policy.answered(), owner.key, predicted(GOAL), TOL, ahead=1)
    (hold,) = policy.chain
    solve(hold)
    new_goal = (1.2, 1.3)
    for k in range(3):
        start = (GOAL[0] + 0.01 * k, GOAL[1] - 0.01)  # within the interim tolerance
        assert policy.candidate(start, LEG, new_goal, TOL, owner.key) in (None, *policy.chain)
        interim = policy.branch(owner.key, start, LEG, TOL)
        assert interim is hold
        policy.take_interim(interim)
        policy.after_answer(policy.answered(), owner.key, predicted(GOAL, new_goal), TOL, 1)
        assert policy.chain[0].prediction.goal == new_goal
    assert hold in policy.kept
    # A goal met before, named again: the chain takes its kept step, no solve.
    solve(policy.chain[0])
    submitted = len(owner.submitted)
    assert policy.goal_changed(owner.key, GOAL)
    assert policy.chain == [hold] and len(owner.submitted) == submitted


def test_the_kept_steps_are_bounded_and_the_least_recently_used_go(owner):
    policy = AnswerPolicy(owner.submit, owner.cancel, owner.on_done, key_of=lambda c: c, kept=3)

    def solved(k):
        goal = (1.0 + 0.05 * k, 1.0)
        policy.after_answer(policy.answered(), owner.key, predicted(goal, goal), TOL, 1)
        solve(policy.chain[0])
        return policy.chain[0]

    preps = [solved(k) for k in range(3)]
    policy.drop()  # the solved ones stay kept
    assert policy.kept == preps[::-1]
    policy.take_interim(preps[0])  # used: kept longest
    preps.append(solved(3))
    policy.drop()
    assert policy.kept == [preps[3], preps[0], preps[2]]
    policy.forget()
    assert policy.kept == [] and policy.chain == []


def test_a_step_of_other_settings_is_not_kept(owner):
    policy = owner.policy()
    policy.after_answer(policy.answered(), owner.key, predicted(), TOL, 1)
    old = policy.chain[0]
    policy.after_answer(policy.answered(), ("other",), predicted(), TOL, 1)
    assert policy.chain[0] is not old and policy.chain[0].key == ("other",)
    assert owner.cancelled == [old.future]  # it was still being solved


def test_a_new_goal_prepares_again_and_keeps_the_solved_step_on_stand_by(owner):
    policy = owner.policy()
    assert not policy.goal_changed(owner.key, (1.2, 1.2))  # nothing prepared
    policy.after_answer(policy.answered(), owner.key, predicted(), TOL, 1)
    first = policy.chain[0]
    assert not policy.goal_changed(owner.key, GOAL)  # the same goal
    solve(first)
    assert policy.goal_changed(owner.key, (1.2, 1.2))
    new = policy.chain[0]
    assert new.prediction.goal == (1.2, 1.2) and new.prediction.start == first.prediction.start
    assert policy.standby is first
    # A request for the new goal is not answered by the stand-by (another
    # goal): the new step is its candidate; for the old goal, the stand-by.
    assert policy.candidate(GOAL, LEG, (1.2, 1.2), TOL) is new
    assert policy.candidate(GOAL, LEG, GOAL, TOL) is first


def test_a_missed_request_keeps_the_solved_steps_as_interim_answers(owner):
    policy = owner.policy()
    policy.after_answer(policy.answered(), owner.key, predicted(), TOL, 1)
    first = policy.chain[0]
    solve(first)
    policy.goal_changed(owner.key, (1.2, 1.2))
    unsolved = policy.chain[0]
    wide = interim_tolerance(TOL)
    assert wide.height == INTERIM_TOLERANCE.height and wide.leg == TOL.leg
    # A request 3 cm off the prediction (noise, a goal change): no prepared
    # answer, but the solved step is its interim answer; the unsolved one is
    # stopped and not kept.
    near = (1.1 + 0.03, 1.0 - 0.03)
    assert policy.branch(owner.key, near, LEG, TOL) is first
    assert policy.chain == [] and owner.cancelled == [unsolved.future]
    assert policy.spares == [first]
    # Beyond the interim tolerance, another leg state, other settings: none.
    far = (1.1 + 0.06, 1.0)
    assert policy.interim_for(owner.key, far, LEG, TOL) is None
    assert policy.interim_for(owner.key, near, (0.95, 0.0), TOL) is None
    assert policy.interim_for(("other",), near, LEG, TOL) is None
    # Answered once as a spare, and kept (even where it had left the kept
    # steps): the interim answer again at the next apex near its start.
    policy.kept = []
    policy.take_interim(first)
    assert policy.spares == [] and policy.kept == [first]
    assert policy.interim_for(owner.key, (1.1 + 0.01, 1.0 - 0.02), LEG, TOL) is first
    # A plan of the request's own clears the spares.
    policy.spares = [first]
    policy.planned()
    assert policy.spares == []
    assert ErrorCode.TIMEOUT in INTERIM_CODES and ErrorCode.BUSY not in INTERIM_CODES


def test_a_goals_hold_step_being_solved_goes_on_when_the_chain_is_dropped(owner):
    """A chain towards a goal, then that goal's hold step (start = goal), both
    being solved: a request off the prediction drops the chain. The step
    towards the goal is stopped; the hold step, the stand-in at that goal,
    goes on (at most HOLDING of them), is kept once solved, and answers a
    later request from near the goal as its interim answer."""
    policy = owner.policy()
    s = (1.05, 1.0)
    policy.after_answer(policy.answered(), owner.key, predicted(s), TOL, ahead=2)
    to_goal = policy.chain[0]
    solve(to_goal)
    policy.extend(owner.key, 2)
    hold = policy.chain[1]
    assert hold.prediction.start == hold.prediction.goal == GOAL
    policy.after_answer(policy.answered(), owner.key, predicted((1.0, 1.1), s), TOL, ahead=2)
    again = policy.chain[0]  # another step, being solved: the chain is dropped for it
    assert owner.cancelled == [] and policy.holding == [hold]
    assert policy.branch(owner.key, (1.2, 1.3), LEG, TOL) is None
    assert owner.cancelled == [again.future] and policy.holding == [hold]
    solve(hold)
    policy.settle(hold)
    assert policy.holding == [] and policy.kept[0] is hold
    assert policy.interim_for(owner.key, (1.1 + 0.01, 1.0 - 0.02), LEG, TOL, (1.3, 1.3)) is hold
    # At most HOLDING go on; the rest are stopped as before.
    for k in range(HOLDING + 1):
        goal = (1.0 + 0.01 * k, 1.0)
        policy.submit(owner.key, predicted(goal, goal))
    policy.drop(owner.key)
    assert len(policy.holding) == HOLDING and len(owner.cancelled) == 2


def test_a_step_towards_the_goal_asked_for_goes_on_when_a_request_misses_it(owner):
    """A step towards the goal being solved (a cold solve into a new region,
    longer than a step) and a request off its prediction (estimate noise)
    towards the same goal: the chain is dropped but that step goes on (at
    most ONWARD of them), is kept once solved, and is the interim answer
    near its start; a request towards another goal stops it."""
    policy = owner.policy()
    far = (1.2, 1.3)
    policy.after_answer(policy.answered(), owner.key, predicted(GOAL, far), TOL, ahead=1)
    onward = policy.chain[0]
    near = (1.1 + 0.01, 1.0 - 0.02)
    assert policy.branch(owner.key, near, LEG, TOL, far) is None
    assert owner.cancelled == [] and policy.onward == [onward] and policy.chain == []
    # The chain set up after the request's answer solves beside it; a second
    # miss drops that one (ONWARD is held), not the first.
    policy.after_answer(policy.answered(), owner.key, predicted(near, far), TOL, ahead=1)
    again = policy.chain[0]
    policy.branch(owner.key, (1.1 - 0.01, 1.0), LEG, TOL, far)
    assert len(policy.onward) == ONWARD and owner.cancelled == [again.future]
    solve(onward)
    policy.settle(onward)
    assert policy.onward == [] and policy.kept[0] is onward
    assert policy.interim_for(owner.key, near, LEG, TOL, far) is onward
    # Without the goal (or towards another), the step is stopped as before.
    elsewhere = (1.14, 1.0)  # not the kept step's start: solved anew
    policy.after_answer(policy.answered(), owner.key, predicted(elsewhere, far), TOL, ahead=1)
    other = policy.chain[0]
    policy.branch(owner.key, near, LEG, TOL, far)
    assert policy.onward == [other]
    policy.branch(owner.key, near, LEG, TOL, (1.0, 0.8))
    assert policy.onward == [] and owner.cancelled[-1] is other.future
    policy.after_answer(policy.answered(), owner.key, predicted(elsewhere, far), TOL, ahead=1)
    third = policy.chain[0]
    policy.branch(owner.key, near, LEG, TOL)
    assert policy.onward == [] and owner.cancelled[-1] is third.future


def test_the_hold_step_is_solved_first_where_nothing_solved_starts_at_the_next_apex(owner):
    """An answer whose next step goes towards another goal: the step that
    holds the answered plan's goal is submitted first (where nothing solved
    starts at the next apex, and once), kept when solved, and is the interim
    answer there; none where the next step is itself the hold, or where a
    solved step starts there."""
    policy = owner.policy()
    hold = predicted()  # from GOAL towards GOAL
    towards = predicted(goal=(1.2, 1.2))
    policy.after_answer(policy.answered(), owner.key, towards, TOL, 1, hold=hold)
    assert [p for p, _ in owner.submitted] == [hold, towards]  # the hold step first
    (held,) = policy.holding
    policy.after_answer(policy.answered(), owner.key, towards, TOL, 1, hold=hold)
    assert len(owner.submitted) == 2  # being solved: not again
    solve(held)
    policy.settle(held)
    assert policy.holding == [] and policy.kept[0] is held
    near = (1.1 + 0.01, 1.0 - 0.01)
    assert policy.branch(owner.key, near, LEG, TOL) is held  # the stand-in at that apex
    # A solved step starts there (the hold, kept): no other hold solve.
    policy.after_answer(policy.answered(), owner.key, towards, TOL, 1, hold=hold)
    assert [p for p, _ in owner.submitted].count(hold) == 1
    # The next step is itself the hold (the goal reached): nothing apart.
    other = Owner()
    fresh = other.policy()
    fresh.after_answer(fresh.answered(), other.key, hold, TOL, 1, hold=hold)
    assert [p for p, _ in other.submitted] == [hold] and fresh.holding == []
    fresh.forget()
    assert fresh.chain == [] and fresh.holding == []


def test_spares_are_each_solved_step_once_and_at_most_the_spare_count(owner):
    policy = owner.policy()
    held = []
    for k in range(SPARES + 2):
        prep = policy.submit(owner.key, predicted((1.0 + 0.01 * k, 1.0)))
        solve(prep)
        held.append(prep)
    policy.standby = held[0]  # held twice: counted once
    policy.spares = [held[1]]
    steps = policy.solved_steps()
    assert steps == held[:SPARES] and len({id(p) for p in steps}) == SPARES


def test_what_a_robot_with_no_answer_runs_is_published_once_after_the_chain_is_set_up(owner):
    policy = owner.policy()
    answer_no = policy.answered()
    assert policy.to_publish(owner.key) is None  # nothing prepared
    policy.after_answer(answer_no, owner.key, predicted(), TOL, 1)
    first = policy.chain[0]
    assert policy.to_publish(owner.key) is None  # not solved yet
    solve(first)
    assert policy.to_publish(owner.key) is first
    assert policy.to_publish(owner.key) is None  # once
    # A new goal: the stand-by was published; the new step once it is solved.
    policy.goal_changed(owner.key, (1.2, 1.2))
    assert policy.to_publish(owner.key) is None
    solve(policy.chain[0])
    assert policy.to_publish(owner.key) is policy.chain[0]
    # An answer counted whose chain is not set up yet: nothing (what is held
    # follows the answer before).
    policy.answered()
    policy.goal_changed(owner.key, (1.3, 1.3))
    solve(policy.chain[0])
    assert policy.to_publish(owner.key) is None
    # Other settings than the chain's: nothing.
    policy.after_answer(policy.answers, owner.key, predicted(goal=(1.3, 1.3)), TOL, 1)
    assert policy.to_publish(("other",)) is None


def test_a_refused_solve_prepares_nothing(owner):
    owner.refuse = True
    policy = owner.policy()
    policy.after_answer(policy.answered(), owner.key, predicted(), TOL, 1)
    assert policy.chain == [] and policy.candidate(GOAL, LEG, GOAL, TOL) is None
    policy.after_answer(policy.answered(), owner.key, None, TOL, 1)  # no prediction
    assert policy.chain == []


def test_a_prepared_step_whose_solve_was_lost_is_solved_again_once(owner):
    """The solver process died under a prepared step's solve (its future
    failed): resubmit starts it again (on the warm reserve), and where the
    new solve is lost too, not a third time; a solved step, or one no longer
    in the chain, is not sent again."""
    policy = owner.policy()
    policy.after_answer(policy.answered(), owner.key, predicted(), TOL, ahead=1)
    (prep,) = policy.chain
    prep.future.set_exception(RuntimeError("the solver process ended (exit code -11)"))
    assert policy.resubmit(prep, owner.key)
    assert len(owner.submitted) == 2 and owner.submitted[1][0] == prep.prediction
    assert prep.future is owner.submitted[1][1]
    prep.future.set_exception(RuntimeError("the solver process ended (exit code -11)"))
    assert not policy.resubmit(prep, owner.key) and len(owner.submitted) == 2
    policy.after_answer(policy.answered(), owner.key, predicted(goal=(1.2, 1.1)), TOL, ahead=1)
    (other,) = policy.chain
    solve(other)
    assert not policy.resubmit(other, owner.key)  # solved
    assert not policy.resubmit(prep, owner.key)  # no longer prepared
    assert len(owner.submitted) == 3


def test_what_the_wait_for_a_prepared_step_leaves_of_the_budget():
    assert budget_left(None, 5.0, 0.01) == (None, False)
    assert budget_left(0.2, 0.05, 0.01) == (pytest.approx(0.15), False)
    assert budget_left(0.2, 0.195, 0.01) == (0.01, True)


def test_a_step_that_leads_where_nothing_is_solved_gives_way_to_a_hold_step(owner):
    """hold_instead: a step towards a new goal whose next apex has no solved
    step yet (a busy machine) is answered by the old goal's hold step, which
    the robot can run again; once the step after it is solved, or where no
    such hold is held, the step itself."""
    policy = owner.policy()
    policy.after_answer(policy.answered(), owner.key, predicted(GOAL), TOL, ahead=1)
    (hold,) = policy.chain
    solve(hold)
    x = (1.2, 1.3)  # where the step towards the new goal arrives
    towards = plan_to(x, start=GOAL)
    assert policy.continues(owner.key, hold.ready[0], TOL)  # it holds its goal
    assert not policy.continues(owner.key, towards, TOL)
    assert policy.hold_instead(owner.key, towards, GOAL, LEG, TOL) is hold
    assert policy.hold_instead(owner.key, towards, GOAL, LEG, TOL, exclude=hold) is None
    # From an apex the hold step does not start near: nothing to hold.
    far = (GOAL[0] + 0.2, GOAL[1])
    assert policy.hold_instead(owner.key, plan_to(x, start=far), far, LEG, TOL) is None
    # What a robot with no answer would run next: the chain's first leads
    # to x, where nothing is solved, so the hold step is published instead.
    # (Published at once, before that step is solved, and not again after.)
    policy.after_answer(policy.answered(), owner.key, predicted(GOAL, x), TOL, 1)
    assert policy.to_publish(owner.key, TOL) is hold
    solve(policy.chain[0])
    assert policy.to_publish(owner.key, TOL) is None
    # The step after it solved (from x to y): it leads to y, where nothing
    # is solved, so the step to x does not continue either; the chain being
    # full (ahead 1), the step that holds y is prepared (once), and once it is
    # solved both continue, and the step to x is answered.
    y = (1.25, 1.3)
    policy.after_answer(policy.answered(), owner.key, predicted(x, y), TOL, 1)
    solve(policy.chain[0])
    assert not policy.continues(owner.key, towards, TOL)
    assert policy.hold_instead(owner.key, towards, GOAL, LEG, TOL) is hold
    assert policy.extend(owner.key, 1, TOL) is None
    (y_hold,) = policy.holding
    assert y_hold.prediction.start == y and y_hold.prediction.goal == y
    policy.extend(owner.key, 1, TOL)
    assert policy.holding == [y_hold]  # being solved: not again
    solve(y_hold)
    policy.settle(y_hold)
    assert policy.continues(owner.key, towards, TOL)
    assert policy.hold_instead(owner.key, towards, GOAL, LEG, TOL) is None
    # Other settings' steps do not count.
    assert not policy.continues(("other",), towards, TOL)


def test_interim_answers_rank_a_step_that_continues_then_the_goal_then_the_start(owner):
    """interim_for ranks the steps that may stand in: one that continues
    before one that leads where nothing is solved (the robot would reach an
    apex with one step's time for a solve: a fall on a busy machine), then
    the goal nearest the request's, then the nearest start."""
    policy = owner.policy()
    a, b, c = (1.2, 1.1), (1.15, 1.0), (1.1, 1.2)
    to_c = policy.submit(owner.key, predicted(a, c))  # to c, where nothing is solved
    here_hold = policy.submit(owner.key, predicted(a, a))  # holds a: runs again and again
    to_b = policy.submit(owner.key, predicted(a, b))  # to b, whose hold is solved
    b_hold = policy.submit(owner.key, predicted(b, b))
    for prep in (to_c, here_hold, to_b, b_hold):
        solve(prep)
    assert not policy.continues(owner.key, to_c.ready[0], TOL)
    assert policy.continues(owner.key, to_b.ready[0], TOL)
    # The step to c is the nearest to the goal asked for, but leads nowhere
    # solved: of the others, the one whose goal is nearest the request's.
    assert policy.interim_for(owner.key, a, LEG, TOL, goal=c) is here_hold
    assert policy.interim_for(owner.key, a, LEG, TOL, goal=(1.14, 1.0)) is to_b
    # Only the step to c may stand in (the others are held no more): it does,
    # as the one plan held (better than none).
    policy.kept = [to_c]
    policy.chain = []
    assert policy.interim_for(owner.key, a, LEG, TOL, goal=a) is to_c
    # Two holds of one goal from starts near the request: the nearer start.
    policy.kept = []
    near = policy.submit(owner.key, predicted((1.2, 1.1 + 0.004), a))
    farther = policy.submit(owner.key, predicted((1.2, 1.1 + 0.02), a))
    solve(farther, plan_to(a, start=farther.prediction.start))
    solve(near, plan_to(a, start=near.prediction.start))
    policy.chain = [farther, near]
    assert policy.interim_for(owner.key, a, LEG, TOL, goal=b) is near
    assert policy.branch(owner.key, a, LEG, TOL, b) is near


def test_a_step_continues_where_the_held_steps_after_it_reach_a_hold_or_a_loop(owner):
    """continues follows the solved steps held from where a plan arrives: a
    step continues where they reach a step that holds its goal, or come back
    to a step on the way (a loop the robot can run); not where they end at
    an apex with nothing solved."""
    policy = owner.policy()
    a, b, c = (1.2, 1.1), (1.15, 1.0), (1.1, 1.2)
    a_to_b = policy.submit(owner.key, predicted(a, b))
    b_to_c = policy.submit(owner.key, predicted(b, c))
    for prep in (a_to_b, b_to_c):
        solve(prep)
    assert not policy.continues(owner.key, b_to_c.ready[0], TOL)
    assert not policy.continues(owner.key, a_to_b.ready[0], TOL)  # c: nothing solved
    assert not policy.safe_from(owner.key, a, LEG, TOL)
    c_to_a = policy.submit(owner.key, predicted(c, a))  # back to a: a loop a, b, c
    solve(c_to_a)
    assert policy.continues(owner.key, a_to_b.ready[0], TOL)
    assert policy.continues(owner.key, b_to_c.ready[0], TOL)
    assert policy.safe_from(owner.key, a, LEG, TOL)
    # The loop broken, a hold at c serves as well.
    policy.chain = [a_to_b, b_to_c]
    policy.kept = [a_to_b, b_to_c]
    assert not policy.continues(owner.key, a_to_b.ready[0], TOL)
    c_hold = policy.submit(owner.key, predicted(c, c))
    solve(c_hold)
    assert policy.continues(owner.key, a_to_b.ready[0], TOL)
