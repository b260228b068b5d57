"""How the ``ccc_planner`` node runs: its executor, QoS of its services, and logging of unexpected errors.

* :class:`GuardedExecutor` runs the topic callbacks like a SingleThreadedExecutor and the requests of services
  in a reentrant callback group (the planner's) on worker threads; it survives an exception raised by any
  callback (also rclpy's own: a ``/clock`` message with ``sec = -1`` raises ValueError inside rclpy's time
  source): it is logged, the message is dropped and spinning continues.
* :data:`SERVICE_QOS` holds a burst of requests (keep last ``SERVICE_QUEUE_DEPTH``) instead of rclpy's 10.
* :class:`UnexpectedErrors` logs an unexpected exception with its traceback the first time it is raised
  from a place, and with one line (and a count) after that.
* :class:`CallbackGuard` wraps the node's callbacks: counted while they run, an unexpected exception logged
  (never propagated), a service always answered.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ConditionReachedException, ShutdownException, SingleThreadedExecutor, TimeoutException
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.task import Task
from rosgraph_msgs.msg import Clock

#: Requests a service queues before the middleware drops the oldest (rclpy's default is 10).
SERVICE_QUEUE_DEPTH = 1000
SERVICE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=SERVICE_QUEUE_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
#: Worker threads of the service requests (the topic, timer and parameter callbacks run in the spinning thread).
SERVICE_THREADS = 3
#: Seconds the spinning thread waits for a busy worker when every one of them is taken.
WORKER_POLL = 0.005


class UnexpectedErrors:
    """Logs unexpected exceptions: the traceback once per raising place, a one-line count afterwards."""

    def __init__(self, logger: RcutilsLogger) -> None:
        self._logger = logger
        self._seen: dict[tuple[str, str, int], int] = {}
        self._lock = threading.Lock()  # service requests report from worker threads

    def refused(self, topic: str, exc: BaseException) -> None:
        """Log a message on ``topic`` that rclpy itself refused (one warning line, no traceback)."""
        self._logger.warning(f"refused a message on {topic}: {exc}")

    def report(self, where: str, exc: BaseException) -> None:
        """Log ``exc``, raised in ``where`` (a callback or service name)."""
        frames = traceback.extract_tb(exc.__traceback__)
        origin = (type(exc).__name__, frames[-1].filename, frames[-1].lineno) if frames else (type(exc).__name__, "", 0)
        with self._lock:
            count = self._seen.get(origin, 0) + 1
            self._seen[origin] = count
        if count == 1:
            text = "".join(traceback.format_exception(exc))
            self._logger.error(f"unexpected error in {where} (the node keeps running):\n{text}")
        else:
            self._logger.error(
                f"unexpected error in {where} again ({count} times; traceback above): {type(exc).__name__}: {exc}"
            )


class ServiceRefusal(RuntimeError):
    """A request the node answers with error code UNKNOWN and this message (no traceback: not a bug)."""


class NoTimeSourceError(ServiceRefusal):
    """A service call while the clock reads 0 and the request carries no stamp."""


class NodeInactiveError(ServiceRefusal):
    """A service call while the lifecycle node is not active (configured but inactive)."""


class CallbackGuard:
    """Wraps callbacks so that none takes the node down, and counts the running ones (see :meth:`wait_idle`).

    ``context_ok``: whether the node's context still runs (errors of callbacks cut short by a shutdown are
    dropped silently); ``on_error``: told the exception after it was logged (the node reports it on
    /diagnostics).
    """

    def __init__(self, errors: UnexpectedErrors, context_ok: Callable[[], bool],
                 on_error: Callable[[Exception], None]) -> None:
        self.errors = errors
        self._context_ok = context_ok
        self._on_error = on_error
        self._in_flight = 0
        self._idle = threading.Condition()

    def tracked(self, callback: Callable[..., Any]) -> Callable[..., Any]:
        """``callback`` counted while it runs."""

        def run(*args: Any) -> Any:
            with self._idle:
                self._in_flight += 1
            try:
                return callback(*args)
            finally:
                with self._idle:
                    self._in_flight -= 1
                    self._idle.notify_all()

        return run

    def wait_idle(self, timeout: float) -> bool:
        """Wait until no wrapped callback runs; returns whether that happened within ``timeout`` s."""
        with self._idle:
            return self._idle.wait_for(lambda: self._in_flight == 0, timeout)

    def guarded(self, callback: Callable[..., Any]) -> Callable[..., Any]:
        """``callback`` such that an unexpected exception is logged with its traceback (once per place) and
        passed to ``on_error``, never propagated (the callback then returns ``None``)."""

        def run(*args: Any) -> Any:
            try:
                return callback(*args)
            except Exception as exc:  # noqa: BLE001 - a callback must never take the node down; logged below
                if self._context_ok():
                    self.errors.report(getattr(callback, "__name__", "callback"), exc)
                    self._on_error(exc)
                return None

        return self.tracked(run)

    def answered(self, service: Callable[[Any, Any], Any], fill_error: Callable[[Any, Exception], None]
                 ) -> Callable[[Any, Any], Any]:
        """A service callback that always answers: a :class:`ServiceRefusal` or an unexpected exception (logged
        with its traceback) becomes ``fill_error(response, exc)``."""

        def run(request: Any, response: Any) -> Any:
            try:
                return service(request, response)
            except ServiceRefusal as exc:
                fill_error(response, exc)
            except Exception as exc:  # noqa: BLE001 - a service must always answer; logged with its traceback
                self.errors.report(service.__name__, exc)
                fill_error(response, exc)
            return response

        return self.tracked(run)


def refusing_unknown_transitions(change_state: Callable[[Any, Any], Any], logger: RcutilsLogger
                                 ) -> Callable[[Any, Any], Any]:
    """A lifecycle node's ChangeState service callback answering ``success = False`` (and logging a warning) for a
    transition the current state does not have: rclpy's own raises RCLError into the executor and never answers."""

    def run(request: Any, response: Any) -> Any:
        try:
            return change_state(request, response)
        except rclpy_implementation.RCLError as exc:
            logger.warning(f"refused lifecycle transition {request.transition.id} {request.transition.label!r}: {exc}")
            response.success = False
            return response

    return run


class GuardedExecutor(SingleThreadedExecutor):
    """The node's executor: every callback runs in the spinning thread, as in a SingleThreadedExecutor,
    except the requests of services in a ReentrantCallbackGroup (the planner's services), which run on
    ``service_threads`` worker threads (also their response is serialized there), so a slow request holds
    up neither the topics nor the other requests. The other services (lifecycle transitions, parameters)
    run in the spinning thread: they create and destroy the node's entities and change its configuration.

    An exception escaping a callback (also rclpy's own, e.g. a ``/clock`` with ``sec = -1``) is logged
    and spinning continues. While the context shuts down (SIGINT/SIGTERM), errors of callbacks cut short
    by the shutdown (e.g. "publisher's context is invalid") are expected and dropped silently.

    Why not rclpy's MultiThreadedExecutor: it moves the topic callbacks onto the pool too, and the node's
    topic-to-path latency and throughput measured worse with it (the node benchmark of ``make bench``).
    """

    def __init__(self, errors: UnexpectedErrors, service_threads: int = SERVICE_THREADS, **kwargs: Any) -> None:
        """``kwargs`` go to SingleThreadedExecutor (e.g. ``context``)."""
        super().__init__(**kwargs)
        self._errors = errors
        self._service_pool = ThreadPoolExecutor(service_threads, thread_name_prefix="ccc_service")
        self._submitted: set[Task] = set()
        self._submitted_lock = threading.Lock()
        self._worker_done = threading.Event()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait for one ready callback and run it (service requests: hand it to a worker thread)."""
        try:
            handler, entity, _ = self.wait_for_ready_callbacks(timeout_sec=timeout_sec)
        except (TimeoutException, ShutdownException, ConditionReachedException):
            return
        if not isinstance(entity, Service) or not isinstance(entity.callback_group, ReentrantCallbackGroup):
            self._run(handler, entity)  # also the lifecycle and parameter services: they change the node
            return
        with self._submitted_lock:
            queued = handler in self._submitted
            self._submitted.add(handler)
        if queued:  # rclpy offers a queued, not yet running request again: wait for a worker instead of spinning
            self._worker_done.wait(WORKER_POLL)
            self._worker_done.clear()
            return
        self._service_pool.submit(self._run_service, handler)

    def _run_service(self, handler: Task) -> None:
        try:
            self._run(handler)
        finally:
            with self._submitted_lock:
                self._submitted.discard(handler)
            self._worker_done.set()

    def _run(self, handler: Task, entity: object = None) -> None:
        try:
            handler()
            if handler.exception() is not None:
                raise handler.exception()
        except ValueError as exc:
            if isinstance(entity, Subscription) and entity.msg_type is Clock:  # rclpy's time source refused it
                if self.context.ok():  # (e.g. sec = -1): a bad message, not a bug
                    self._errors.refused(entity.topic_name, exc)
            elif self.context.ok():
                self._errors.report("a callback", exc)
        except Exception as exc:  # noqa: BLE001 - any callback's error: logged with its traceback, never fatal
            if self.context.ok():
                self._errors.report("a callback", exc)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """Stop spinning and wait (up to ``timeout_sec``) for the running service requests."""
        done = super().shutdown(timeout_sec)
        self._service_pool.shutdown(wait=True, cancel_futures=True)
        return done


def try_shutdown_quietly() -> None:
    """``rclpy.try_shutdown()``, also when a signal handler shuts the default context down at the same moment:
    rclpy checks ``ok()`` and then shuts down, and a signal's shutdown in between made it raise RCLError
    "rcl_shutdown already called" (a traceback and exit status 1 on SIGTERM, seen once in a CI run)."""
    try:
        rclpy.try_shutdown()
    except rclpy_implementation.RCLError:
        if rclpy.ok():
            raise
