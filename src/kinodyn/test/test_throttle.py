# SPDX-License-Identifier: Apache-2.0
"""kinodyn.ros.throttle: at most one message per period, the first at once, the rest counted."""
from kinodyn.ros import throttle
from kinodyn.ros.throttle import Throttle


def test_one_message_per_period(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(throttle.time, 'monotonic', lambda: now[0])
    log = Throttle(1.0)
    assert log.due()                      # the first is logged at once
    answers = []
    for _ in range(10):
        now[0] += 0.05
        answers.append(log.due())
    assert answers == [False] * 10 and log.suppressed == 10
    now[0] = 101.0                        # a period after the first
    assert log.due() and log.suppressed == 0
    assert not log.due()


def test_call_sites_are_throttled_apart():
    loss, rejection = Throttle(5.0), Throttle(5.0)
    assert loss.due() and rejection.due()
    assert not loss.due() and not rejection.due()
