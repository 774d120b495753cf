# SPDX-License-Identifier: Apache-2.0
"""
An executor that runs one callback group on a thread of its own and the rest in its own thread.

:class:`BackgroundGroupExecutor` is rclpy's single-threaded executor except for one callback
group, the *background* group, whose callbacks run on one worker thread. A long callback there
(rrp_ik's solve_ik_batch of 10^6 poses) does not hold up the others, and the others do not pay
the MultiThreadedExecutor's hand-over to a thread pool on every call (about a quarter of a
solve_ik round trip here, BENCHMARKS.md). The background group should be mutually exclusive:
the executor offers none of its callbacks while one of them runs, so one worker suffices.

Only public rclpy API: :meth:`Executor.wait_for_ready_callbacks` gives the next ready
callback as a task, which this executor calls here or hands to the worker. The nodes spin on
kinodyn's lean wait loop (:func:`kinodyn.ros.rclpy_compat.lean_executor`, which does the same
with a background group); this executor is its fallback when rclpy lacks the API that loop
calls.
"""
import queue
import threading
from typing import Callable, List, Optional

from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.callback_groups import CallbackGroup
from rclpy.context import Context
from rclpy.executors import (ConditionReachedException, Executor, ExternalShutdownException,
                             ShutdownException, TimeoutException)
from rclpy.task import Future


class BackgroundGroupExecutor(Executor):
    """Runs callbacks in the spinning thread, those of ``background`` on one worker thread."""

    def __init__(self, background: CallbackGroup, *, context: Optional[Context] = None):
        """Run the callbacks of ``background`` (a callback group) on a worker thread."""
        super().__init__(context=context)
        self._background = background
        self._running: List[Future] = []
        # The worker starts here, not at the first callback: a stop signal raises
        # KeyboardInterrupt in the spinning thread, and one that came while a thread was being
        # started could leave it running unknown to shutdown().
        self._handlers: queue.SimpleQueue = queue.SimpleQueue()
        self._worker = threading.Thread(target=self._work, name='background', daemon=True)
        self._worker.start()

    def _work(self) -> None:
        """Run the handed-over callbacks (rclpy tasks) one after the other, until None."""
        while True:
            handler = self._handlers.get()
            if handler is None:
                return
            handler()               # a task: it keeps the callback's exception for result()

    def _spin_once_until(self, timeout_sec: Optional[float],
                         condition: Callable[[], bool] = lambda: False) -> None:
        try:
            handler, entity, _ = self.wait_for_ready_callbacks(timeout_sec, None, condition)
        except (ExternalShutdownException, ShutdownException, TimeoutException,
                ConditionReachedException):
            handler = None
        if handler is None:
            pass
        elif getattr(entity, 'callback_group', None) is self._background:
            self._handlers.put(handler)
            self._running.append(handler)
        else:
            handler()
            handler.result()        # raise the callback's exception, as rclpy's executors do
        # also after a time-out: a worker's exception must not wait for another callback
        for task in [task for task in self._running if task.done()]:
            self._running.remove(task)
            task.result()

    def spin_once(self, timeout_sec: Optional[float] = None) -> None:
        """Wait for one ready callback (at most ``timeout_sec``) and run it or hand it over."""
        self._spin_once_until(timeout_sec)

    def spin_once_until_future_complete(self, future: Future,
                                        timeout_sec: Optional[float] = None) -> None:
        """Like :meth:`spin_once`, returning early once ``future`` is done."""
        future.add_done_callback(lambda _: self.wake())
        self._spin_once_until(timeout_sec, future.done)

    def shutdown(self, timeout_sec: Optional[float] = None) -> bool:
        """
        Stop executing callbacks (:meth:`Executor.shutdown`), after the worker's has finished.

        The worker's callback uses the executor's guard condition when it ends, which the base
        class destroys: so the callback that runs there (at most one: the group is mutually
        exclusive) finishes first, whatever ``timeout_sec`` says.
        """
        self._handlers.put(None)
        self._worker.join()
        return super().shutdown(timeout_sec)


def lock_parameter_services(node) -> threading.Lock:
    """
    Return a lock that ``node``'s SetParameters and SetParametersAtomically services hold.

    A callback on another thread that takes it reads the node's model only between two whole
    parameter calls (see :func:`holding`).
    """
    lock = threading.Lock()
    for service in node.services:
        if service.srv_type in (SetParameters, SetParametersAtomically):
            service.callback = holding(lock, service.callback)
    return lock


def holding(lock: threading.Lock, callback):
    """
    Return ``callback`` (a service callback) that runs with ``lock`` held.

    A SetParameters call sets its parameters one at a time (it is not atomic): wrapping the
    parameter services lets a background callback that takes the lock read the node's model
    only between two whole parameter calls.
    """
    def locked(request, response):
        with lock:
            return callback(request, response)
    return locked
