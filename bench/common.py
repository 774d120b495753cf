# SPDX-License-Identifier: Apache-2.0
"""Shared helpers of the kinodyn benchmarks: statistics, processes, isolation, memory.

Nothing here asserts on speed: the runner (``bench/run.py``) turns the figures into ratios
against baselines measured in the same run and compares them with the bars of the benchmark
issue.
"""
import os
import random
import select
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from kinodyn.tools.processes import NodeProcess

BENCH_DIR = Path(__file__).resolve().parent
ROOT = BENCH_DIR.parent
RESULTS_DIR = BENCH_DIR / 'results'


# --------------------------------------------------------------------------------------------
# Isolation: one random DDS domain, loopback only, for the whole run (children inherit it).
# --------------------------------------------------------------------------------------------

def isolate_dds() -> int:
    """Pick a random ROS_DOMAIN_ID and keep discovery on this host; returns the domain id."""
    domain = int(os.environ.get('KINODYN_BENCH_DOMAIN') or random.randint(1, 200))
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return domain


# --------------------------------------------------------------------------------------------
# Statistics
# --------------------------------------------------------------------------------------------

def percentiles(samples: Sequence[float], qs=(50, 99)) -> List[float]:
    a = np.asarray(samples, dtype=float)
    if a.size == 0:
        return [float('nan')] * len(qs)
    return [float(v) for v in np.percentile(a, qs)]


def median(values: Sequence[float]) -> float:
    values = [v for v in values if v == v]     # drop NaN
    return statistics.median(values) if values else float('nan')


def best_of(fn, repeats: int) -> List[float]:
    """Run ``fn()`` (which returns a time) ``repeats`` times; all the times."""
    return [fn() for _ in range(repeats)]


# --------------------------------------------------------------------------------------------
# Processes: bench scripts started like installed nodes (own session, killed by group).
# --------------------------------------------------------------------------------------------

STARTED: List[NodeProcess] = []     # every process the run started, for the watchdog


def start_node(*args, **kwargs) -> NodeProcess:
    """An installed node (kinodyn.tools.processes.NodeProcess), registered for the watchdog."""
    proc = NodeProcess(*args, **kwargs)
    STARTED.append(proc)
    return proc


def stop_all(timeout: float = 3.0) -> None:
    """Stop every process still running (SIGINT, then SIGKILL to its group)."""
    for proc in reversed(STARTED):
        try:
            proc.stop(timeout)
        except Exception:       # noqa: BLE001 - best effort on the way out
            pass


class ScriptProcess(NodeProcess):
    """A bench script run as its own process, with NodeProcess's start and stop rules.

    Own session (process group), stdin closed, output to ``log_path``; ``stop()`` sends SIGINT
    and then SIGKILL to the whole group.
    """

    def __init__(self, script: str, args: Sequence[str] = (), log_path: Optional[str] = None,
                 env: Optional[dict] = None, pipes: bool = False):
        """``pipes``: stdin and stdout are pipes for :meth:`command` (stderr goes to the log)."""
        self.argv = [sys.executable, str(BENCH_DIR / script), *args]
        self.log_path = log_path
        self._log = open(log_path, 'wb') if log_path else subprocess.DEVNULL
        self.process = subprocess.Popen(
            self.argv, stdin=subprocess.PIPE if pipes else subprocess.DEVNULL,
            stdout=subprocess.PIPE if pipes else self._log,
            stderr=self._log if pipes else subprocess.STDOUT,
            env=env, start_new_session=True, text=pipes, bufsize=1 if pipes else -1)
        STARTED.append(self)

    def read_line(self, timeout: float) -> Optional[str]:
        """The next line the process prints (pipes), or None after ``timeout`` seconds."""
        ready, _, _ = select.select([self.process.stdout], [], [], timeout)
        if not ready:
            return None
        line = self.process.stdout.readline()
        return line.strip() if line else None

    def command(self, line: str, timeout: float) -> Optional[str]:
        """Send one command line (pipes) and return the answer line, None on time-out."""
        if self.process.poll() is not None:
            return None
        self.process.stdin.write(line + '\n')
        self.process.stdin.flush()
        return self.read_line(timeout)


def log_path(name: str) -> str:
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    return str(RESULTS_DIR / f'{name}.log')


def rss_mib(pid: int) -> float:
    """Resident memory of ``pid`` [MiB] from /proc/PID/status (VmRSS)."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return float('nan')


def peak_rss_mib(pid: int) -> float:
    """VmHWM (the peak resident set size so far) of a process, MiB."""
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of ``pid`` so far [s] (all its threads)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def machine_cpu() -> tuple:
    """(busy, total) CPU jiffies of the whole machine so far, all cores (/proc/stat)."""
    values = [int(v) for v in Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:]]
    idle = values[3] + values[4]                        # idle + iowait
    total = sum(values[:8])                             # guest time is inside user already
    return total - idle, total


def wait_until(predicate, timeout: float, period: float = 0.02) -> bool:
    """Poll ``predicate()`` until it is true (True) or ``timeout`` seconds pass (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period)
    return bool(predicate())


def machine_info() -> Dict[str, str]:
    import platform

    info = {'python': platform.python_version(), 'numpy': np.__version__,
            'cores': str(os.cpu_count())}
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                info['cpu'] = line.split(':', 1)[1].strip()
                break
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('cpu MHz'):
                info['cpu'] += f' @ {float(line.split(":", 1)[1]):.0f} MHz'
                break
    except OSError:
        info['cpu'] = platform.processor() or '?'
    try:
        from importlib.metadata import version
        info['rclpy'] = version('ros-jazzy-rclpy')
        info['pinocchio'] = version('pin')
    except Exception:       # noqa: BLE001 - informational only
        pass
    info['rmw'] = os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)')
    info['load'] = ' '.join(f'{v:.2f}' for v in os.getloadavg())
    return info


def die_with_parent() -> None:
    """Get SIGKILL when the benchmark runner dies (it may itself be SIGKILLed by a timeout)."""
    try:
        import ctypes
        import signal
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
