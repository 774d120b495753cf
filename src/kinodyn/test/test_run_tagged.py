# SPDX-License-Identifier: Apache-2.0
"""
tools/run_tagged.py: make test, demo and bench stop what they started, and nothing else.

A user's node (started as ``make run`` starts it: no run tag) must survive the clean-up of a
run, and so must processes whose command line names the tag or whose tag only starts like it;
the run's own leftovers, in their own sessions, must be gone.
"""
import os
from pathlib import Path
import subprocess
import sys
import time

from helpers import DYNAMICS_CONFIG, IK_CONFIG
from kinodyn.tools.processes import NodeProcess
import pytest

TOOL = Path(__file__).resolve().parents[3] / 'tools' / 'run_tagged.py'
TAG_VARIABLE = 'KINODYN_RUN_TAG'


def untagged_env() -> dict:
    """Return this process's environment without a run tag (``make test`` gives it one)."""
    return {k: v for k, v in os.environ.items() if k != TAG_VARIABLE}


def alive(pid: int) -> bool:
    """Tell whether ``pid`` is running (a zombie is not)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ('Z', 'X')


def wait_for(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def sleeper(env: dict, *args: str) -> subprocess.Popen:
    """Start a process that sleeps for two minutes, ``args`` on its command line."""
    return subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)', *args],
                            env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


@pytest.mark.timeout(90)
def test_clean_up_stops_the_tagged_node_and_spares_the_users(tmp_path):
    tag = f'test-{os.getpid()}-{time.monotonic_ns()}'
    user_env = untagged_env()
    started, sleepers = [], []
    try:
        user = NodeProcess(['rrp_ik_node'], params_file=str(IK_CONFIG), env=user_env,
                           log_path=str(tmp_path / 'user.log'))
        started.append(user)
        tagged = NodeProcess(['ppr_dynamics_node'], params_file=str(DYNAMICS_CONFIG),
                             env={**user_env, TAG_VARIABLE: tag},
                             log_path=str(tmp_path / 'tagged.log'))
        started.append(tagged)
        # not the tag: the tag on the command line only, and a longer value
        named = sleeper(user_env, tag)
        sleepers.append(named)
        longer = sleeper({**user_env, TAG_VARIABLE: tag + '0'})
        sleepers.append(longer)
        for node in (user, tagged):
            assert wait_for(lambda: 'ready' in node.output(), 40.0), node.output()

        result = subprocess.run([sys.executable, str(TOOL), '--kill', tag], env=user_env,
                                capture_output=True, text=True, timeout=30)
        assert result.returncode == 0, result.stderr
        assert str(tagged.pid) in result.stderr

        assert tagged.wait(10.0) == 0, tagged.output()       # SIGTERM: a clean stop
        assert user.poll() is None, user.output()
        assert alive(named.pid) and alive(longer.pid)
    finally:
        for proc in sleepers:
            proc.kill()
            proc.wait()
        codes = [node.stop(timeout=10.0) for node in started]
    assert codes[0] == 0, user.output()                       # the user's node, stopped by us


LEAVE_BEHIND = r"""
import subprocess, sys
child = subprocess.Popen(['sleep', '120'], start_new_session=True)
print(child.pid, flush=True)
sys.exit(3)
"""


@pytest.mark.timeout(60)
def test_a_tagged_run_leaves_nothing_behind_and_keeps_its_exit_code():
    user = sleeper(untagged_env())
    try:
        result = subprocess.run([sys.executable, str(TOOL), sys.executable, '-c', LEAVE_BEHIND],
                                env=untagged_env(), capture_output=True, text=True, timeout=30)
        assert result.returncode == 3, result.stderr
        left = int(result.stdout.split()[0])
        assert wait_for(lambda: not alive(left), 10.0), f'{left} is still running'
        assert 'left behind' in result.stderr
        assert alive(user.pid)
    finally:
        user.kill()
        user.wait()
