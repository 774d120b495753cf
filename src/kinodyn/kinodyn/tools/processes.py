# SPDX-License-Identifier: Apache-2.0
"""
Starting installed kinodyn nodes as processes, with a hard bound on how they stop.

Used by the demo, the process-level tests and the benchmarks. A process stuck inside rclpy's
C++ can ignore a signal, so every node runs in its own session (process group) and is stopped
with SIGINT (or SIGTERM) first, then SIGKILL to the whole group.
"""
import os
from pathlib import Path
import signal
import subprocess
from typing import List, Optional, Sequence

from ament_index_python.packages import get_package_prefix, get_package_share_directory


def executable(name: str, package: str = 'kinodyn') -> str:
    """Path of an installed console script, as ``ros2 run PACKAGE NAME`` would find it."""
    path = Path(get_package_prefix(package)) / 'lib' / package / name
    if not path.is_file():
        raise FileNotFoundError(f'{name} is not installed in {path.parent} (run colcon build)')
    return str(path)


def config_file(name: str, package: str = 'kinodyn') -> str:
    """
    Return the path of an installed parameter file.

    For example ``config_file('rrp_ik.yaml')``.
    """
    return str(Path(get_package_share_directory(package)) / 'config' / name)


def description_file(name: str, package: str = 'kinodyn') -> str:
    """Return the path of an installed robot description (a file of share/kinodyn/urdf/)."""
    return str(Path(get_package_share_directory(package)) / 'urdf' / name)


class NodeProcess:
    """
    One node process: ``with NodeProcess(['rrp_ik_node'], params_file=...) as node: ...``.

    stdout and stderr go to ``log_path`` (or are discarded). ``stop()`` returns the exit code.
    ``prefix`` is a command that runs the node in turn and then becomes it (exec), such as
    ``['ip', 'netns', 'exec', 'NS']``.
    """

    def __init__(self, command: Sequence[str], params_file: Optional[str] = None,
                 ros_args: Sequence[str] = (), log_path: Optional[str] = None,
                 env: Optional[dict] = None, prefix: Sequence[str] = ()):
        argv: List[str] = [*prefix, executable(command[0]), *command[1:]]
        if params_file or ros_args:
            argv += ['--ros-args']
            if params_file:
                argv += ['--params-file', params_file]
            argv += list(ros_args)
        self.argv = argv
        self.log_path = log_path
        self._log = open(log_path, 'wb') if log_path else subprocess.DEVNULL
        self.process = subprocess.Popen(
            argv, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
            env=env, start_new_session=True)

    @property
    def pid(self) -> int:
        return self.process.pid

    def poll(self) -> Optional[int]:
        return self.process.poll()

    def output(self) -> str:
        """Return what the process has printed so far (needs ``log_path``)."""
        return Path(self.log_path).read_text(errors='replace') if self.log_path else ''

    def wait(self, timeout: float) -> Optional[int]:
        """Exit code, or None when still running after ``timeout`` seconds."""
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout: float = 10.0, sig: int = signal.SIGINT) -> int:
        """
        Send ``sig`` (SIGINT, as Ctrl-C, or SIGTERM, as launch and systemd), then SIGKILL.

        SIGKILL goes to the whole group after ``timeout`` seconds; returns the exit code.
        """
        if self.process.poll() is None:
            self.signal_group(sig)
            if self.wait(timeout) is None:
                self.signal_group(signal.SIGKILL)
                self.process.wait()
        self.signal_group(signal.SIGKILL)   # anything the node left behind in its group
        if self._log is not subprocess.DEVNULL:
            self._log.close()
            self._log = subprocess.DEVNULL
        return self.process.returncode

    def signal_group(self, sig: int) -> None:
        """Send ``sig`` to the node's process group (nothing when the group is gone)."""
        try:
            os.killpg(self.process.pid, sig)
        except ProcessLookupError:
            pass

    def __enter__(self) -> 'NodeProcess':
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
