# SPDX-License-Identifier: Apache-2.0
"""
The places where kinodyn relies on rclpy beyond its public API (checked: rclpy 7.1.6).

Nothing else in the package touches rclpy's private API. Each function checks what it relies
on and falls back to the public behaviour when that is missing:

- :class:`QueuedTaker` takes the messages that are already queued on a subscription, inside
  its callback, through ``subscription.handle.take_message`` (what the executor itself calls).
  rclpy hands a callback one message per executor cycle and rebuilds its wait set every cycle,
  which caps a node near 2 kHz on the benchmark machine (BENCHMARKS.md). Fallback: nothing is
  taken, the executor delivers the rest one per callback.
- :func:`is_interrupted_conversion` recognises a Ctrl-C that landed while rclpy converted a
  taken message into Python objects: the KeyboardInterrupt then reaches the caller as
  pybind11's ``Unable to convert call argument`` RuntimeError; one that landed inside rclpy's
  C++ code (a take) reaches it as a SystemError caused by the KeyboardInterrupt. Fallback: only
  an error raised after the context was shut down counts as a clean stop.
- :func:`publisher_calls` returns a publisher's ``publish_raw`` and ``get_subscription_count``
  as its handle's own methods. rclpy's ``Publisher.publish`` and ``get_subscription_count``
  enter the handle's context at every call, 0.7–1.3 µs of the 1.1 µs and 4 µs they take here,
  which a dynamics node pays up to six times per state (BENCHMARKS.md). Fallback: the public
  methods.
- :class:`LeanExecutor` (made by :func:`lean_executor`) is a wait loop with one
  ``_rclpy.WaitSet`` reused at every wake-up and the callbacks called directly, through the
  handles' ``take_message``, ``service_take_request``, ``take_response`` and ``call_timer``
  (what rclpy's executor calls), and the entities' ``_callback_type`` and ``_futures``.
  Fallback (:data:`LEAN_SUPPORTED` false): rclpy's SingleThreadedExecutor, or
  :class:`kinodyn.ros.executors.BackgroundGroupExecutor` for a node with a background group.
"""
from contextlib import ExitStack
from functools import partial
import inspect
import queue
import threading
import time
from typing import Any, Callable, NamedTuple, Optional, Tuple

import rclpy
from rclpy import executors
from rclpy.callback_groups import CallbackGroup
from rclpy.context import Context
from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.utilities import timeout_sec_to_nsec

# pybind11's wording for an exception raised while converting a call argument.
_CONVERSION_ERROR = 'Unable to convert call argument'


class QueuedTaker:
    """Takes the messages already queued on ``subscription``, one ``take()`` at a time."""

    def __init__(self, subscription):
        """Check that the subscription has what taking needs."""
        self._subscription = subscription
        handle = getattr(subscription, 'handle', None)
        self.supported = (callable(getattr(handle, 'take_message', None))
                          and hasattr(subscription, 'msg_type') and hasattr(subscription, 'raw'))

    def take(self) -> Optional[Tuple[Any, dict]]:
        """
        Return the next queued (message, message info), or None when none is queued.

        None also when taking is missing, and inside a callback the lean loop calls (it takes
        the queued messages itself, MAX_TAKES_PER_WAKE and TAKE_BUDGET_NS at most). The info
        is rclpy's MessageInfo dict, as a callback with two parameters receives it.

        A take that fails with TypeError (another rclpy signature) switches taking off for good.
        """
        subscription = self._subscription
        if not self.supported or getattr(_dispatching, 'subscription', None) is subscription:
            return None
        try:
            with subscription.handle:      # as the executor takes: no destruction meanwhile
                taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        except InvalidHandle:              # the subscription is being destroyed
            return None
        except TypeError:
            self.supported = False
            return None
        return taken


class PublisherCalls(NamedTuple):
    """What a streaming node calls on one of its publishers, per message."""

    publish: Callable[[bytes], None]       # a serialized message, as Publisher.publish(bytes)
    subscription_count: Callable[[], int]  # as Publisher.get_subscription_count()


def publisher_calls(publisher) -> PublisherCalls:
    """
    Return ``publisher``'s raw publish and subscription count, called on its handle directly.

    For the thread that spins the node only: rclpy's methods guard the handle against being
    destroyed during the call, which these skip; the nodes destroy their publishers after
    spinning, and a call after that raises rclpy's RCLError ("publisher pointer is invalid")
    as the guarded one raises InvalidHandle. Without those methods on the handle: the public
    ``publish`` and ``get_subscription_count``.
    """
    handle = getattr(publisher, 'handle', None)
    publish_raw = getattr(handle, 'publish_raw', None)
    count = getattr(handle, 'get_subscription_count', None)
    if callable(publish_raw) and callable(count):
        return PublisherCalls(publish_raw, count)
    return PublisherCalls(publisher.publish, publisher.get_subscription_count)


def is_interrupted_conversion(exc: Exception, context=None) -> bool:
    """Tell whether ``exc`` is a Ctrl-C (or a shutdown of ``context``) that stopped rclpy."""
    if isinstance(exc.__cause__, KeyboardInterrupt):
        # The signal's KeyboardInterrupt inside rclpy's C++ code (a take, say): CPython reports
        # it as a SystemError ('returned a result with an exception set') caused by it.
        return True
    return not rclpy.ok(context=context) or _CONVERSION_ERROR in str(exc)


# The lean wait loop ------------------------------------------------------------------------------

# Messages (or requests) taken from one subscription (or service) per wake-up at most: what has
# queued is taken in the same wake-up, and the bound keeps the other entities served under a flood.
MAX_TAKES_PER_WAKE = 64
# [ns] ... and for this long at most: messages that each take long to handle (a JointState of
# 10^5 joints, a trajectory of 10^4 points) keep the other entities served too.
TAKE_BUDGET_NS = 10_000_000
# The subscription whose callback the lean loop is calling, per thread: its QueuedTaker then
# takes nothing (the loop takes the queued messages itself, within its bounds).
_dispatching = threading.local()
# [s] The waitables (the QoS event handlers: incompatible QoS, incompatible type; two per
# publisher and subscription) are waited on at least this often, not at every wake-up: twelve
# of them cost Fast DDS's wait more than all the other entities of a dynamics node together
# (15 of 33 µs of CPU per wake-up, measured). An event stays ready until taken, so one that
# comes meanwhile is handled at most this late.
WAITABLES_PERIOD = 0.1
WAITABLES_DUE_NS = int(WAITABLES_PERIOD * 1e9)


# What spin_until_future_complete passes as the time left (rclpy 7.1.6; no such class: ()).
_TIMEOUT_OBJECT = getattr(executors, 'TimeoutObject', ())
# How a subscription callback is called: with the message only, or with its info too.
_MESSAGE_ONLY = getattr(getattr(Subscription, 'CallbackType', None), 'MessageOnly', None)


def _lean_api_present() -> bool:
    """Tell whether rclpy has the private API the lean loop calls (rclpy 7.1.6 has)."""
    try:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        wait_set = _rclpy.WaitSet
    except (ImportError, AttributeError):
        return False
    if _MESSAGE_ONLY is None:
        return False
    needed = ('clear_entities', 'add_subscription', 'add_guard_condition', 'add_timer',
              'add_client', 'add_service', 'add_event', 'wait', 'get_ready_entities')
    entities = ((_rclpy.Subscription, ('take_message',)), (_rclpy.Service, (
        'service_take_request',)), (_rclpy.Timer, ('call_timer', 'is_timer_ready')),
        (_rclpy.Client, ('take_response',)))
    return (all(callable(getattr(wait_set, name, None)) for name in needed)
            and all(callable(getattr(kind, name, None)) for kind, names in entities
                    for name in names))


LEAN_SUPPORTED = _lean_api_present()


class LeanExecutor(Executor):
    """
    A single-threaded executor with one wait set for its nodes' entities, reused every wake-up.

    What rclpy's SingleThreadedExecutor does, without rebuilding its wait set, its entity lists
    and a task per callback at every wake-up (more than half of a 1 kHz node's CPU time here,
    BENCHMARKS.md). The entity lists (subscriptions, timers, services with the parameter
    services, clients, guard conditions, waitables such as the QoS event handlers) are built
    once and again only when they change (a node creates or destroys one, a node is added or
    removed: rclpy wakes the executor then). Every wake-up re-adds them to the same wait set
    (rcl_wait clears what was not ready), waits, and calls the ready callbacks directly:
    timers (``call_timer`` first), subscriptions (every queued message, up to
    MAX_TAKES_PER_WAKE and for TAKE_BUDGET_NS at most, through ``handle.take_message``), node
    guard conditions, clients, services (``service_take_request``, the callback,
    ``send_response``; as many and as long at most), and the waitables
    (their ``execute`` runs as an rclpy task, as do futures' done callbacks; they are waited on
    every WAITABLES_PERIOD, not at every wake-up). The handles stay
    in use (entered) while the wait set holds them, so a destroyed entity goes only after the
    next rebuild.

    ``background``: a callback group (mutually exclusive) whose callbacks run one at a time on a
    worker thread, the take included; its entities are left out of the wait set while one runs
    (rrp_ik's solve_ik_batch: the other callbacks go on meanwhile, kinodyn.ros.executors).

    Callbacks must be plain functions (a coroutine function is refused with TypeError at the
    first wake-up); callback groups other than ``background`` are not consulted: everything
    else runs in the spinning thread, one callback at a time, as on rclpy's single-threaded
    executor. Use :func:`lean_executor`, which falls back to rclpy's executors when rclpy lacks
    what this one calls.
    """

    def __init__(self, *, context: Optional[Context] = None,
                 background: Optional[CallbackGroup] = None):
        """Make the executor (its wait set comes at the first wake-up)."""
        super().__init__(context=context)
        self._background = background
        self._changed = True           # the entities must be gathered again
        self._cycle_lock = threading.RLock()
        self._stack: Optional[ExitStack] = None     # the handles in use, with the wait set
        self._wait_set = None
        self._adds = ()
        self._background_adds = ()
        self._waitables = ()
        self._ready = ()
        self._busy = False             # a background callback runs
        self._waitables_due = 0        # [ns, time.monotonic_ns] when they are next waited on
        self._worker_error: Optional[BaseException] = None
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._worker = None
        if background is not None:
            # Started here, not at the first callback: a stop signal raises KeyboardInterrupt
            # in the spinning thread, and one that came while a thread was being started could
            # leave it running unknown to shutdown().
            self._worker = threading.Thread(target=self._work, name='background', daemon=True)
            self._worker.start()

    # What makes the entities be gathered again ---------------------------------------------

    def wake(self) -> None:
        """Wake the loop; it gathers the entities again (rclpy calls this when they change)."""
        self._changed = True
        super().wake()

    def add_node(self, node) -> bool:
        """Add a node (:meth:`Executor.add_node`); its entities join at the next wake-up."""
        self._changed = True
        return super().add_node(node)

    def remove_node(self, node) -> None:
        """Remove a node (:meth:`Executor.remove_node`); its entities leave the wait set."""
        self._changed = True
        super().remove_node(node)

    # Spinning ------------------------------------------------------------------------------

    def spin_once(self, timeout_sec=None) -> None:
        """Wait once (at most ``timeout_sec``, None: until something is ready); run what is."""
        if isinstance(timeout_sec, _TIMEOUT_OBJECT):
            timeout_sec = timeout_sec.timeout
        with self._cycle_lock:
            if self._is_shutdown:
                return
            if not self._context.ok():
                raise ExternalShutdownException()
            if self._changed or self._wait_set is None:
                self._build()
            self._wake_up(timeout_sec_to_nsec(timeout_sec))
        error, self._worker_error = self._worker_error, None
        if error is not None:
            raise error            # a background callback's exception, as rclpy raises them

    def spin_once_until_future_complete(self, future: Future, timeout_sec=None) -> None:
        """Like :meth:`spin_once`, returning early once ``future`` is done."""
        future.add_done_callback(lambda _: self.wake())
        if not future.done():
            self.spin_once(timeout_sec)

    def spin(self) -> None:
        """Run callbacks until the executor or its context is shut down."""
        try:
            while self._context.ok() and not self._is_shutdown:
                self.spin_once()
        finally:
            with self._cycle_lock:
                self._release()

    def shutdown(self, timeout_sec: Optional[float] = None) -> bool:
        """
        Stop (:meth:`Executor.shutdown`) after the background callback, if one runs, has ended.

        The worker's callback triggers the executor's guard condition when it ends, which the
        base class destroys: so it finishes first, whatever ``timeout_sec`` says.
        """
        if self._worker is not None:
            self._jobs.put(None)
            self._worker.join()
        done = super().shutdown(timeout_sec)
        with self._cycle_lock:
            self._release()
        return done

    # The wait set --------------------------------------------------------------------------

    def _release(self) -> None:
        """Let go of the handles and the wait set (destroyed entities then go)."""
        stack, self._stack = self._stack, None
        self._wait_set = None
        self._adds = self._background_adds = self._waitables = self._ready = ()
        if stack is not None:
            stack.close()

    def _build(self) -> None:
        """Gather the nodes' entities, hold their handles, make the wait set and the dispatch."""
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        self._changed = False
        self._release()
        stack = ExitStack()
        try:
            counts = [0] * 6      # subscriptions, guard conditions, timers, clients, services,
            adds, background_adds, waitables = [], [], []      # events
            ready = {kind: {} for kind in ('timer', 'subscription', 'guard_condition',
                                           'client', 'service')}
            plain = self._background

            def hold(entity, handle, kind: str, slot: int, dispatch) -> None:
                if (dispatch is not None
                        and inspect.iscoroutinefunction(getattr(entity, 'callback', None))):
                    raise TypeError(f'LeanExecutor runs plain callbacks, not the coroutine '
                                    f'{entity.callback!r}: spin this node on an rclpy executor')
                try:
                    stack.enter_context(handle)
                except InvalidHandle:       # destroyed meanwhile
                    return
                counts[slot] += 1
                background = plain is not None and getattr(
                    entity, 'callback_group', None) is plain
                (background_adds if background else adds).append(('add_' + kind, handle))
                if dispatch is not None:
                    ready[kind][handle.pointer] = (
                        (lambda job=dispatch: self._hand_over(job)) if background else dispatch)

            for node in self.get_nodes():
                for timer in node.timers:
                    hold(timer, timer.handle, 'timer', 2, partial(_fire_timer, timer))
                for subscription in node.subscriptions:
                    hold(subscription, subscription.handle, 'subscription', 0,
                         partial(_take_messages, subscription))
                for guard in node.guards:
                    hold(guard, guard.handle, 'guard_condition', 1,
                         guard.callback and partial(guard.callback))
                for client in node.clients:
                    hold(client, client.handle, 'client', 3,
                         partial(_take_responses, self, client))
                for service in node.services:
                    hold(service, service.handle, 'service', 4, partial(_serve, service))
                for waitable in node.waitables:
                    try:
                        stack.enter_context(waitable)
                    except InvalidHandle:
                        continue
                    number = waitable.get_num_entities()
                    for slot, field in enumerate(('num_subscriptions', 'num_guard_conditions',
                                                  'num_timers', 'num_clients', 'num_services',
                                                  'num_events')):
                        counts[slot] += getattr(number, field)
                    waitables.append(waitable)
            for guard in (self._guard, self._sigint_gc):      # wake-ups only: no callback
                if guard is not None:
                    hold(guard, guard.handle, 'guard_condition', 1, None)
            stack.enter_context(self._context.handle)
            wait_set = _rclpy.WaitSet(*counts, self._context.handle)
        except BaseException:
            stack.close()
            raise
        self._stack, self._wait_set = stack, wait_set
        # bound methods of this wait set: one attribute lookup less per entity and wake-up
        self._adds = tuple((getattr(wait_set, add), handle) for add, handle in adds)
        self._background_adds = tuple((getattr(wait_set, add), handle)
                                      for add, handle in background_adds)
        self._waitables = tuple(waitables)
        self._ready = tuple((kind, table) for kind, table in ready.items() if table)

    def _wake_up(self, timeout_ns: int) -> None:
        """One wake-up: add the entities, wait, run every ready callback and pending task."""
        wait_set = self._wait_set
        wait_set.clear_entities()
        for add, handle in self._adds:
            add(handle)
        if not self._busy:
            for add, handle in self._background_adds:
                add(handle)
        waitables = self._waitables
        if waitables:
            now = time.monotonic_ns()
            if now >= self._waitables_due:
                self._waitables_due = now + WAITABLES_DUE_NS
                for waitable in waitables:
                    waitable.add_to_wait_set(wait_set)
            else:                 # not this time: wake up when they are due at the latest
                due = self._waitables_due - now
                timeout_ns = due if timeout_ns < 0 else min(timeout_ns, due)
                waitables = ()
        wait_set.wait(timeout_ns)
        if self._is_shutdown:
            return
        if not self._context.ok():
            raise ExternalShutdownException()
        for waitable in waitables:
            if waitable.is_ready(wait_set):
                for future in waitable._futures:
                    future._set_executor(self)
                self.create_task(waitable.execute, waitable.take_data())
        for kind, table in self._ready:
            ready = wait_set.get_ready_entities(kind)
            for pointer in ready:
                dispatch = table.get(pointer)
                if dispatch is not None:
                    dispatch()
                    if self._changed or self._is_shutdown:
                        return         # an entity went or came: gather again first
        if self._tasks:
            self._run_tasks()

    def _run_tasks(self) -> None:
        """Run the pending rclpy tasks (waitables, futures' done callbacks, create_task)."""
        with self._tasks_lock:
            tasks = list(self._tasks)
        for task, _, _ in tasks:
            if not task.executing() and not task.done():
                task()
        with self._tasks_lock:
            self._tasks = [entry for entry in self._tasks if not entry[0].done()]
        for task, _, _ in tasks:
            if task.done():
                task.result()      # raise the callback's exception, as rclpy's executors do

    # The background group ------------------------------------------------------------------

    def _hand_over(self, job) -> None:
        self._busy = True
        self._jobs.put(job)

    def _work(self) -> None:
        """Run the handed-over callbacks one after the other, until None."""
        while True:
            job = self._jobs.get()
            if job is None:
                return
            try:
                job()
            except BaseException as exc:   # noqa: BLE001 - raised by spin_once, in its thread
                self._worker_error = exc
            finally:
                self._busy = False
                guard = self._guard
                try:
                    if guard is not None:
                        guard.trigger()     # back into the wait set
                except InvalidHandle:
                    pass


def _fire_timer(timer) -> None:
    handle = timer.handle
    if handle.is_timer_ready():        # as rclpy: rcl can report a cancelled timer ready
        handle.call_timer()
        timer.callback()


def _take_messages(subscription) -> None:
    handle, msg_type, raw = subscription.handle, subscription.msg_type, subscription.raw
    deadline = time.monotonic_ns() + TAKE_BUDGET_NS
    _dispatching.subscription = subscription
    try:
        for _ in range(MAX_TAKES_PER_WAKE):
            taken = handle.take_message(msg_type, raw)
            if taken is None:
                return
            if subscription._callback_type is _MESSAGE_ONLY:
                subscription.callback(taken[0])
            else:
                subscription.callback(*taken)
            if time.monotonic_ns() > deadline:
                return
    finally:
        _dispatching.subscription = None


def _serve(service) -> None:
    handle, srv_type = service.handle, service.srv_type
    deadline = time.monotonic_ns() + TAKE_BUDGET_NS
    for _ in range(MAX_TAKES_PER_WAKE):
        request, header = handle.service_take_request(srv_type.Request)
        if header is None:
            return
        service.send_response(service.callback(request, srv_type.Response()), header)
        if time.monotonic_ns() > deadline:
            return


def _take_responses(executor: Executor, client) -> None:
    handle, response_type = client.handle, client.srv_type.Response
    deadline = time.monotonic_ns() + TAKE_BUDGET_NS
    for _ in range(MAX_TAKES_PER_WAKE):
        if time.monotonic_ns() > deadline:
            return
        header, response = handle.take_response(response_type)
        if header is None:
            return
        try:
            future = client.get_pending_request(header.request_id.sequence_number)
        except KeyError:                # the request was cancelled
            continue
        future._set_executor(executor)
        future.set_result(response)


def lean_executor(node, background: Optional[CallbackGroup] = None) -> Executor:
    """
    Return the executor for ``node``: a LeanExecutor, or rclpy's when rclpy lacks its API.

    The one line a node's main needs: ``run_node(MyNode, args, lean_executor)``. The fallback
    is rclpy's SingleThreadedExecutor, or with ``background``
    :class:`kinodyn.ros.executors.BackgroundGroupExecutor` (the group on a worker thread).
    """
    if not LEAN_SUPPORTED:
        if background is not None:
            from kinodyn.ros.executors import BackgroundGroupExecutor
            return BackgroundGroupExecutor(background, context=node.context)
        return SingleThreadedExecutor(context=node.context)
    return LeanExecutor(context=node.context, background=background)
