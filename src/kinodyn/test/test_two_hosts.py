# SPDX-License-Identifier: Apache-2.0
"""
Two machines: rrp_ik on one host, a client on another, over DDS on a real link.

The test makes the two hosts itself: two network namespaces joined by a veth pair, with
private addresses that exist only inside them (10.213.7.1 and .2), and removes them
afterwards. The node runs in the one, the client (``kinodyn ik --json``) in the other, and the
answer must cross the link: once found by multicast discovery alone
(ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET), once by ROS_STATIC_PEERS alone (range LOCALHOST, each
host naming the other), and with wrong peer addresses it must not arrive at all. Needs root and
iproute2; without them the test is skipped, saying why.
"""
import json
import os
import random
import subprocess
import sys

from helpers import config_arm, IK_CONFIG
from kinodyn.core import rrp
from kinodyn.tools.processes import NodeProcess
import pytest

POSE = (1.1, 0.6, 0.0)
SUBNET = '10.213.7'
NODE_HOST, CLIENT_HOST = f'{SUBNET}.1', f'{SUBNET}.2'
UNUSED = (f'{SUBNET}.201', f'{SUBNET}.202')     # on the link, but no host has them


def ip(*args: str) -> None:
    subprocess.run(['ip', *args], check=True, capture_output=True, timeout=10)


def cannot_run(reason: str) -> None:
    """Skip where namespaces cannot be made; in CI (CI=true, root) that is a failure."""
    if os.environ.get('CI') == 'true':
        pytest.fail(f'{reason}: CI runs as root and must run this test')
    pytest.skip(reason)


@pytest.fixture(scope='module')
def hosts():
    """Yield the names of two network namespaces joined by a veth pair, then remove them."""
    if os.geteuid() != 0:
        cannot_run('network namespaces need root (ip netns add)')
    suffix = f'{os.getpid()}{random.randrange(16**2):02x}'
    names = (f'kinodyn-{suffix}-robot', f'kinodyn-{suffix}-desk')
    links = (f'kd{suffix}r', f'kd{suffix}d')             # interface names: at most 15 chars
    made = []
    try:
        for name in names:
            try:
                ip('netns', 'add', name)
            except (OSError, subprocess.SubprocessError) as exc:
                cannot_run(f'cannot make a network namespace (ip netns add {name}): {exc}')
            made.append(name)
        ip('link', 'add', links[0], 'type', 'veth', 'peer', 'name', links[1])
        for name, link, address in zip(names, links, (NODE_HOST, CLIENT_HOST)):
            ip('link', 'set', link, 'netns', name)
            ip('-n', name, 'addr', 'add', f'{address}/24', 'dev', link)
            ip('-n', name, 'link', 'set', 'lo', 'up')
            ip('-n', name, 'link', 'set', link, 'up')
            ip('-n', name, 'route', 'add', '224.0.0.0/4', 'dev', link)    # DDS multicast
        yield names
    finally:
        for name in made:       # the veth pair goes with its namespaces
            subprocess.run(['ip', 'netns', 'del', name], capture_output=True, timeout=10)


def discovery_env(automatic_range: str, static_peer=None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != 'ROS_STATIC_PEERS'}
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = automatic_range     # ROS_DOMAIN_ID: conftest's
    if static_peer:
        env['ROS_STATIC_PEERS'] = static_peer
    return env


def ask_across(hosts, node_env, client_env, timeout: float, tmp_path):
    """Run rrp_ik on the first host, solve_ik from the second; the answer or None."""
    node_ns, client_ns = hosts
    node = NodeProcess(['rrp_ik_node'], params_file=str(IK_CONFIG), env=node_env,
                       log_path=str(tmp_path / 'rrp_ik.log'),
                       prefix=['ip', 'netns', 'exec', node_ns])
    try:
        client = subprocess.run(
            ['ip', 'netns', 'exec', client_ns, sys.executable, '-m', 'kinodyn.tools.cli', 'ik',
             *map(str, POSE), '--json', '--timeout', str(timeout)],
            env=client_env, capture_output=True, text=True, timeout=timeout + 30,
            start_new_session=True)
        assert node.poll() is None, node.output()
        assert os.readlink(f'/proc/{node.pid}/ns/net') != os.readlink('/proc/self/ns/net')
    finally:
        code = node.stop(timeout=10.0)
    assert code == 0, node.output()
    if client.returncode == 3:                   # no node answered within the timeout
        return None
    assert client.returncode == 0, client.stdout + client.stderr
    return json.loads(client.stdout)


def check_answer(answer) -> None:
    expected = rrp.solve_ik(config_arm(), *POSE)
    assert answer['status'] == int(expected.status), answer
    assert len(expected.solutions) == 2
    assert [s['position'] for s in answer['solutions']] == [
        pytest.approx(branch, abs=1e-12) for branch in expected.solutions]


@pytest.mark.timeout(90)
def test_multicast_discovery_across_hosts(hosts, tmp_path):
    env = discovery_env('SUBNET')
    check_answer(ask_across(hosts, env, env, 20.0, tmp_path))


@pytest.mark.timeout(90)
def test_static_peers_across_hosts(hosts, tmp_path):
    answer = ask_across(hosts, discovery_env('LOCALHOST', CLIENT_HOST),
                        discovery_env('LOCALHOST', NODE_HOST), 20.0, tmp_path)
    check_answer(answer)


@pytest.mark.timeout(90)
def test_wrong_static_peers_give_no_answer(hosts, tmp_path):
    # LOCALHOST keeps multicast on this host: with no right peer nothing finds the node
    answer = ask_across(hosts, discovery_env('LOCALHOST', UNUSED[0]),
                        discovery_env('LOCALHOST', UNUSED[1]), 4.0, tmp_path)
    assert answer is None
