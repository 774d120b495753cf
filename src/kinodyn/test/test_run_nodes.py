# SPDX-License-Identifier: Apache-2.0
"""
tools/run_nodes.sh (``make run``, ``make run-sim``): the nodes it starts, and how it stops.

``make run`` starts rrp_ik and ppr_dynamics, ``make run-sim`` ppr_sim too. Ctrl-C (SIGINT to
the terminal's process group) and SIGTERM to the script stop each of them with exit code 0,
and nothing the script did not start: another rrp_ik node on the same machine keeps running.
"""
import os
from pathlib import Path
import signal
import subprocess
import time

from helpers import IK_CONFIG
from kinodyn.tools.processes import NodeProcess
import pytest

SCRIPT = Path(__file__).resolve().parents[3] / 'tools' / 'run_nodes.sh'


def read_until(path: Path, predicate, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while True:
        text = path.read_text(errors='replace') if path.exists() else ''
        if predicate(text) or time.monotonic() > deadline:
            return text
        time.sleep(0.05)


@pytest.mark.timeout(90)
@pytest.mark.parametrize('args, nodes, sig, to_group', [
    ((), ('rrp_ik', 'ppr_dynamics'), signal.SIGINT, True),
    (('--sim',), ('rrp_ik', 'ppr_dynamics', 'ppr_sim'), signal.SIGTERM, False)],
    ids=['make-run-ctrl-c', 'make-run-sim-sigterm'])
def test_run_nodes_starts_its_nodes_and_stops_only_them(tmp_path, args, nodes, sig, to_group):
    other = NodeProcess(['rrp_ik_node'], params_file=str(IK_CONFIG),
                        log_path=str(tmp_path / 'other.log'))
    log = tmp_path / 'run_nodes.log'
    try:
        with open(log, 'wb') as out:
            script = subprocess.Popen([str(SCRIPT), *args], stdin=subprocess.DEVNULL, stdout=out,
                                      stderr=subprocess.STDOUT, start_new_session=True)
        try:
            text = read_until(log, lambda t: all(f'[{n}]: ready' in t for n in nodes), 40.0)
            assert all(f'[{n}]: ready' in text for n in nodes), text
            time.sleep(0.5)
            if to_group:
                os.killpg(script.pid, sig)      # Ctrl-C: the terminal signals the whole group
            else:
                script.send_signal(sig)         # a supervisor's SIGTERM: the script only
            code = script.wait(20.0)
        finally:
            try:
                os.killpg(script.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            script.wait()
        text = log.read_text(errors='replace')
        assert code == 0, text
        for name in nodes:
            assert f'{name}_node exit 0' in text, text
        if 'ppr_sim' not in nodes:
            assert 'ppr_sim' not in text, text         # make run: no simulator
        assert other.poll() is None, other.output()
    finally:
        assert other.stop(timeout=10.0) == 0, other.output()
