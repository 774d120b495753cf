# SPDX-License-Identifier: Apache-2.0
"""
The two places where kinodyn relies on rclpy beyond its public API (checked: rclpy 7.1.6).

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
"""
from typing import Any, Optional, Tuple

import rclpy
from rclpy.exceptions import InvalidHandle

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

        None also when taking is missing. The info is rclpy's MessageInfo dict, as a callback
        with two parameters receives it.

        A take that fails with TypeError (another rclpy signature) switches taking off for good.
        """
        if not self.supported:
            return None
        subscription = self._subscription
        try:
            with subscription.handle:      # as the executor takes: no destruction meanwhile
                taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        except InvalidHandle:              # the subscription is being destroyed
            return None
        except TypeError:
            self.supported = False
            return None
        return taken


def is_interrupted_conversion(exc: Exception, context=None) -> bool:
    """Tell whether ``exc`` is a Ctrl-C (or a shutdown of ``context``) that stopped rclpy."""
    if isinstance(exc.__cause__, KeyboardInterrupt):
        # The signal's KeyboardInterrupt inside rclpy's C++ code (a take, say): CPython reports
        # it as a SystemError ('returned a result with an exception set') caused by it.
        return True
    return not rclpy.ok(context=context) or _CONVERSION_ERROR in str(exc)
