# SPDX-License-Identifier: Apache-2.0
"""
SIGTERM (what launch and systemd send) and SIGINT stop every node cleanly, at any moment.

Each installed node is started again and again and stopped at a different moment each time:
the first instant its handlers are in place (during the imports), at random times through
start-up, after it said 'ready', with a burst of signals, with SIGINT then SIGTERM. Every try
must end with exit code 0 within a few seconds and no traceback. Before any program's code
runs (the interpreter's own start-up) a signal finds the kernel's default action; the tries
start once /proc/PID/status shows the node's SIGTERM handler (SigCgt).
"""
from concurrent.futures import ThreadPoolExecutor
import random
import signal
import subprocess
import sys
import time

from helpers import DYNAMICS_CONFIG, IK_CONFIG
from kinodyn.tools.processes import NodeProcess
import pytest
from test_chain_ik import UR5
from test_urdf_ik_node import params_file as params_file_of
import yaml


def description_file(directory) -> str:
    """Write a parameter file: the UR5's URDF as robot_description (-p parses it as YAML)."""
    path = directory / 'ur5.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'robot_description': UR5}}}))
    return str(path)


# Each node's parameter file, from the test's directory: the URDF nodes get the UR5's.
NODES = {'rrp_ik_node': lambda directory: IK_CONFIG,
         'ppr_dynamics_node': lambda directory: DYNAMICS_CONFIG,
         'ppr_sim_node': lambda directory: DYNAMICS_CONFIG,
         'urdf_dynamics_node': description_file,
         'urdf_ik_node': lambda directory: params_file_of(directory, UR5, 'tool0'),
         'urdf_sim_node': description_file}
# 16 tries per node: (moment, signals to send)
PLAN = ([('handlers', (signal.SIGTERM,))] * 4
        + [('random', (signal.SIGTERM,))] * 7
        + [('ready', (signal.SIGTERM,))] * 2
        + [('random', (signal.SIGTERM,) * 5)] * 2
        + [('random', (signal.SIGINT, signal.SIGTERM))])
EXIT_BOUND = 5.0        # s from the first signal to the exit


def caught_signals(pid: int) -> int:
    """Return the SigCgt mask of ``pid`` (the signals it has handlers for), 0 when gone."""
    try:
        with open(f'/proc/{pid}/status') as status:
            for line in status:
                if line.startswith('SigCgt:'):
                    return int(line.split()[1], 16)
    except OSError:
        pass
    return 0


def wait_for(predicate, timeout: float, period: float = 0.0005) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(period)
    return True


def stop_try(name: str, moment: str, signals, delay: float, log_path, params_file) -> dict:
    """Start ``name``, signal it at ``moment`` (+ ``delay`` s); what happened."""
    node = NodeProcess([name], params_file=str(params_file), log_path=str(log_path))
    started = time.monotonic()
    try:
        handlers = wait_for(lambda: caught_signals(node.pid) & (1 << (signal.SIGTERM - 1))
                            or node.poll() is not None, 20.0)
        installed = time.monotonic() - started
        if moment == 'ready':
            wait_for(lambda: 'ready' in node.output() or node.poll() is not None, 30.0, 0.01)
        time.sleep(delay)
        sent = time.monotonic()
        for sig in signals:
            node.signal_group(sig)
            time.sleep(0.001)
        code = node.wait(EXIT_BOUND)
        return {'code': code, 'moment': moment, 'after_start': sent - started,
                'handlers': installed if handlers else None,
                'stop_s': time.monotonic() - sent, 'output': node.output()}
    finally:
        node.stop(timeout=1.0)      # SIGKILL to the group if it is still there


@pytest.mark.timeout(90)
@pytest.mark.parametrize('name', sorted(NODES))
def test_sigterm_at_any_moment_exits_0(name, tmp_path):
    rng = random.Random()
    tries = [(moment, signals, 0.0 if moment == 'handlers' else
              rng.uniform(0.0, 0.3) if moment == 'ready' else rng.uniform(0.0, 1.5))
             for moment, signals in PLAN]
    params_file = NODES[name](tmp_path)
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda k: stop_try(name, *tries[k], tmp_path / f'{k}.log',
                                                   params_file), range(len(tries))))
    failed = [r for r in results if r['code'] != 0 or 'Traceback' in r['output']]
    assert not failed, '\n\n'.join(
        f"{r['moment']} at {r['after_start']:.3f} s (handlers after {r['handlers']} s): "
        f"exit {r['code']}\n{r['output'][-2000:]}" for r in failed)
    assert max(r['stop_s'] for r in results) < EXIT_BOUND


SEMANTICS = r"""
import signal, time
from kinodyn.ros import stop_signals
assert stop_signals.install() and stop_signals.install()        # idempotent
signal.raise_signal(signal.SIGTERM)       # outside interruptible (start-up): recorded only
print('recorded', stop_signals.received() == signal.SIGTERM)
try:
    with stop_signals.interruptible(lambda: None):
        print('not raised')
except KeyboardInterrupt:
    print('raised on entry')
time.sleep(stop_signals.REPEAT_AFTER)
try:
    with stop_signals.interruptible(lambda: None):
        signal.raise_signal(signal.SIGINT)
except KeyboardInterrupt:
    print('raised', stop_signals.received() == signal.SIGTERM)
stop_signals.stopping()
signal.raise_signal(signal.SIGTERM)       # during the clean-up: ignored
print('ignored', signal.getsignal(signal.SIGTERM) == signal.SIG_IGN)
"""


@pytest.mark.timeout(30)
def test_signals_are_recorded_in_start_up_raise_in_spin_and_are_ignored_in_clean_up():
    result = subprocess.run([sys.executable, '-c', SEMANTICS], capture_output=True, text=True,
                            timeout=20)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split('\n')[:4] == [
        'recorded True', 'raised on entry', 'raised True', 'ignored True']


# The main thread waits in C where no Python handler runs (as in rcl_wait): the stop signals are
# blocked in it, so the kernel hands them to the wake-up thread, and only the waker can end the
# wait (an Event here, executor.wake in a node).
WAKE = r"""
import os, signal, threading, time
from kinodyn.ros import stop_signals
stop_signals.install()
signal.pthread_sigmask(signal.SIG_BLOCK, stop_signals.STOP_SIGNALS)
wake = threading.Event()
try:
    with stop_signals.interruptible(wake.set):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            wake.wait()
        except KeyboardInterrupt:      # an interrupt that something swallowed
            print('interrupted')
            swallowed = time.monotonic()
        wake.clear()
        wake.wait()                    # until the wake-up thread signals again
except KeyboardInterrupt:
    print('interrupted again', time.monotonic() - swallowed >= stop_signals.REPEAT_AFTER * 0.9)
"""


@pytest.mark.timeout(30)
def test_a_stop_signal_wakes_the_main_thread_and_a_swallowed_one_comes_again():
    result = subprocess.run([sys.executable, '-c', WAKE], capture_output=True, text=True,
                            timeout=20)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split('\n')[:2] == ['interrupted', 'interrupted again True']
