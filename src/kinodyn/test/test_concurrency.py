# SPDX-License-Identifier: Apache-2.0
"""Several client processes hammer solve_ik, compute_fk and compute_dynamics at once."""
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from helpers import DYNAMICS_CONFIG, IK_CONFIG
from kinodyn.tools.processes import NodeProcess
import pytest

CLIENTS = 4
CALLS = 300                     # per client: 100 of each service


def wait_ready(node: NodeProcess, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while 'ready' not in node.output():
        assert node.poll() is None, node.output()
        assert time.monotonic() < deadline, node.output()
        time.sleep(0.1)


@pytest.mark.timeout(150)
def test_every_call_of_concurrent_clients_is_answered_and_right(tmp_path):
    with NodeProcess(['rrp_ik_node'], params_file=str(IK_CONFIG),
                     log_path=str(tmp_path / 'ik.log')) as ik, \
            NodeProcess(['ppr_dynamics_node'], params_file=str(DYNAMICS_CONFIG),
                        log_path=str(tmp_path / 'dyn.log')) as dynamics:
        wait_ready(ik)
        wait_ready(dynamics)
        script = str(Path(__file__).with_name('hammer_client.py'))
        clients = [subprocess.Popen([sys.executable, script, str(CALLS), str(seed)],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                    start_new_session=True)
                   for seed in range(CLIENTS)]
        results = []
        try:
            for client in clients:
                out, err = client.communicate(timeout=100)
                assert client.returncode == 0, err
                results.append(json.loads(out.strip().splitlines()[-1]))
        finally:
            for client in clients:
                if client.poll() is None:
                    os.killpg(client.pid, signal.SIGKILL)   # its own session: only its group
                    client.wait()
        assert ik.poll() is None and dynamics.poll() is None
    assert results == [{'calls': CALLS, 'answered': CALLS, 'wrong': 0}] * CLIENTS
