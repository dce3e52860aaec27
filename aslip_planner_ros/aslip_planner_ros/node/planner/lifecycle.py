"""The planner node's lifecycle: configure (the warm-up in the solver process),
activate, deactivate, cleanup, shutdown, and parameter updates checked as
configure checks them."""

from __future__ import annotations

import time

from lifecycle_msgs.msg import Transition
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn

from ...core.solve.library import check_path
from ...process.pair import SolverPair
from ..params import (
    ALIAS_PARAMETERS,
    LIVE_PARAMETERS,
    PLANNER_PARAMETERS,
    RENAMED_PARAMETERS,
    parameter_values,
    planner_settings,
    settings_from,
)
from .answers import CONFIGURE_TIMEOUT_S


class Lifecycle:
    """Lifecycle transitions and parameter updates of the planner node."""

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Configure at once, blocking (autostart, trigger_configure); the
        change_state service configures in the background instead
        (_on_change_state)."""
        started = self._start_configure()
        if isinstance(started, TransitionCallbackReturn):
            return started
        try:
            out = started.prepared.result(timeout=CONFIGURE_TIMEOUT_S)
        except Exception as exc:  # the worker's, or TimeoutError
            out = exc
        return self._finish_configure(out)

    async def _configure_in_background(self) -> TransitionCallbackReturn:
        started = self._start_configure()
        if isinstance(started, TransitionCallbackReturn):
            return started
        try:
            out = await self._wait_for(started.prepared, CONFIGURE_TIMEOUT_S)
        except Exception as exc:
            out = exc
        return self._finish_configure(out)

    def _start_configure(self):
        """Check the parameters and start the solver process, whose warm-up
        (the library loaded and checked against the NLP, every solver built)
        then runs on its own: the worker, or FAILURE."""
        try:
            settings = planner_settings(self)
            check_path(settings.library, settings.library_learn)
        except ValueError as exc:  # LibraryError too
            self.get_logger().error(f"configure failed: INVALID_PARAMETERS: {exc}")
            return TransitionCallbackReturn.FAILURE
        prepare = {"config": settings.config.to_dict(), "library": settings.library}
        prepare["learn"] = settings.library_learn
        prepare["leg_states"] = settings.plan_from_leg_state
        prepare["warm_recent"] = self._job(settings, None)["warm_recent"]
        prepare["build"] = bool(self.get_parameter("warm_up").value)
        self._configure_started = (settings, time.perf_counter())
        reserve = bool(self.get_parameter("solver_reserve").value)
        log = self.get_logger()
        self._worker = SolverPair(prepare, log.warning, reserve, on_warm=log.info)
        return self._worker

    def _finish_configure(self, out) -> TransitionCallbackReturn:
        """SUCCESS with the warm-up's answer out, or FAILURE (out an
        exception, or a failure's code) with the solver process ended."""
        settings, t0 = self._configure_started
        if self._refused_as_duplicate("configure"):
            self._release()
            return TransitionCallbackReturn.FAILURE
        try:
            if isinstance(out, Exception):
                raise out
            if out.failed:
                raise RuntimeError(f"{out.code}: {out.reason}")
            if out.warning:
                self.get_logger().warning(out.warning)
        except Exception as exc:
            self.get_logger().error(f"configure failed: warm-up: {type(exc).__name__}: {exc}")
            self._release()
            return TransitionCallbackReturn.FAILURE
        self._settings = settings
        self.get_logger().info(f"configured: solvers built in {time.perf_counter() - t0:.1f} s")
        return TransitionCallbackReturn.SUCCESS

    async def _on_change_state(self, request, response):
        """The change_state service. Configure runs as a coroutine that awaits
        the warm-up (~10 s), so the executor goes on answering get_state
        (state 'configuring' meanwhile), parameters and the plan service
        (INACTIVE); the other transitions are quick and run as rclpy runs
        them. (The duplicate-name check after the warm-up still blocks: until
        DISCOVERY_S after the node's start, and DUPLICATE_LISTEN_S more where
        the graph holds another node of this name.)"""
        sm = self._state_machine
        transition = request.transition.id
        try:
            if request.transition.label:
                transition = sm.get_transition_by_label(request.transition.label)
        except Exception:  # rclpy's RCLError: no such transition from this state
            response.success = False
            return response
        if self._configuring:
            self.get_logger().warning("change_state refused: configure is in progress")
            response.success = False
            return response
        if transition != Transition.TRANSITION_CONFIGURE:
            return self._stock_change_state(request, response)
        try:
            sm.trigger_transition_by_id(transition, True)  # to 'configuring', published
        except Exception:
            response.success = False
            return response
        initial = LifecycleState(state_id=sm.current_state[0], label=sm.current_state[1])
        self._configuring = True
        try:
            result = await self._configure_in_background()
        except Exception as exc:  # as rclpy takes a callback's exception: ERROR
            self.get_logger().error(f"configure failed: {type(exc).__name__}: {exc}")
            result = TransitionCallbackReturn.ERROR
        finally:
            self._configuring = False
        sm.trigger_transition_by_label(result.to_label(), True)
        if result == TransitionCallbackReturn.ERROR:  # to errorprocessing: on_error
            sm.trigger_transition_by_label(self.on_error(initial).to_label(), True)
        response.success = result == TransitionCallbackReturn.SUCCESS
        return response

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._refused_as_duplicate("activate"):
            return TransitionCallbackReturn.FAILURE
        self._active = True
        self.get_logger().info("active: serving 'plan' and 'plan_step'")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self._policy.drop()
        self._policy.planned()
        self.get_logger().info("inactive: requests are answered INACTIVE; solvers kept")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def begin_shutdown(self):
        """Stop taking requests and stop the solve in progress (its caller is
        answered CANCELED) before the process exits."""
        self._shutting_down = True
        self._active = False
        if self._busy.locked() and self._worker is not None:
            self._worker.cancel_all()

    def idle(self) -> bool:
        return not self._busy.locked()

    def _release(self):
        self._active = False
        self._settings = None
        self._policy.forget()
        if self._worker is not None:
            self._worker.close()
            self._worker = None

    def destroy_node(self):
        self._release()
        self._predicting.shutdown(wait=False, cancel_futures=True)
        self._actions.destroy()
        return super().destroy_node()

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Every update is checked as configure checks it and refused with the
        reason; while configured, only LIVE_PARAMETERS change (and take effect
        at the next request)."""
        names = PLANNER_PARAMETERS.keys() | ALIAS_PARAMETERS.keys() | RENAMED_PARAMETERS.keys()
        changed = {p.name: p.value for p in params if p.name in names}
        if not changed:
            return SetParametersResult(successful=True)
        fixed = sorted(set(changed) - LIVE_PARAMETERS - RENAMED_PARAMETERS.keys())
        if (self._settings is not None or self._configuring) and fixed:
            return SetParametersResult(
                successful=False,
                reason=f"{', '.join(fixed)}: shapes the problem built at configure; set it "
                "while unconfigured (cleanup, set, configure)",
            )
        try:
            settings = settings_from({**parameter_values(self), **changed})
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=f"INVALID_PARAMETERS: {exc}")
        if self._settings is not None:
            self._settings = settings
        return SetParametersResult(successful=True)
