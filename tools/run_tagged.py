#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""
Run a command, then stop what it left behind, and nothing else.

``make test``, ``make demo`` and ``make bench`` run through this tool:

    python3 tools/run_tagged.py COMMAND [ARG...]    # exit code: the command's

It puts ``KINODYN_RUN_TAG=<random>`` into the command's environment; every process of the
run inherits it, the node processes too, although they run in their own sessions where no
process-group kill reaches. When the command has exited, the processes whose environment
(``/proc/PID/environ``, fixed at their exec, never their command line) holds exactly that
entry get SIGTERM, and SIGKILL after a grace period. A process the run did not start cannot
hold the tag, so the nodes a user runs with ``make run`` from the same workspace are safe.

    python3 tools/run_tagged.py --kill TAG          # only the clean-up, for the tag TAG

SIGINT or SIGTERM to this tool is passed on to the command (a second one as SIGKILL); the
clean-up follows as usual. Linux only (/proc; pidfd where the kernel has it).
"""
import argparse
import os
from pathlib import Path
import secrets
import select
import signal
import subprocess
import sys
import time
from typing import Dict, List, Optional

TAG_VARIABLE = 'KINODYN_RUN_TAG'
GRACE = 3.0     # s between SIGTERM and SIGKILL for a leftover process


def tag_entry(tag: str) -> bytes:
    """Return the environment entry that marks the processes of run ``tag``."""
    return f'{TAG_VARIABLE}={tag}'.encode()


def has_tag(pid: int, entry: bytes) -> bool:
    """Tell whether the environment ``pid`` was started with holds exactly ``entry``."""
    try:
        environ = Path(f'/proc/{pid}/environ').read_bytes()
    except OSError:         # gone, or not ours to read
        return False
    return entry in environ.split(b'\0')


def tagged_processes(tag: str) -> List[int]:
    """Return the ids of the running processes that carry the tag (never this one)."""
    entry, me = tag_entry(tag), os.getpid()
    return sorted(pid for pid in (int(p.name) for p in Path('/proc').iterdir()
                                  if p.name.isdigit())
                  if pid != me and has_tag(pid, entry))


def _command_line(pid: int) -> str:
    try:
        raw = Path(f'/proc/{pid}/cmdline').read_bytes()
    except OSError:
        return '?'
    return raw.replace(b'\0', b' ').decode(errors='replace').strip()[:120]


class _Handle:
    """A process found by its tag: a pidfd (where there is one), so a reused pid is safe."""

    def __init__(self, pid: int, entry: bytes):
        self.pid = pid
        self.fd: Optional[int] = None
        try:
            self.fd = os.pidfd_open(pid)
        except (AttributeError, OSError):
            self.fd = None
        # checked once more after the pidfd exists: the pidfd cannot point at a newer process
        self.valid = has_tag(pid, entry)

    def signal(self, sig: int) -> None:
        try:
            if self.fd is not None:
                signal.pidfd_send_signal(self.fd, sig)
            else:
                os.kill(self.pid, sig)
        except (ProcessLookupError, OSError):
            pass

    def alive(self) -> bool:
        if self.fd is not None:
            return not select.select([self.fd], [], [], 0)[0]   # readable once it has exited
        return Path(f'/proc/{self.pid}').exists()

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)


def kill_tagged(tag: str, grace: float = GRACE, log=sys.stderr) -> List[int]:
    """SIGTERM the processes that carry ``tag``, SIGKILL those left after ``grace`` s."""
    entry = tag_entry(tag)
    handles = [h for h in (_Handle(pid, entry) for pid in tagged_processes(tag)) if h.valid]
    if handles:
        print(f'run_tagged: stopping {len(handles)} process(es) this run left behind: '
              + '; '.join(f'{h.pid} {_command_line(h.pid)}' for h in handles), file=log)
    for handle in handles:
        handle.signal(signal.SIGTERM)
    deadline = time.monotonic() + grace
    while any(h.alive() for h in handles) and time.monotonic() < deadline:
        time.sleep(0.05)
    for handle in handles:
        if handle.alive():
            handle.signal(signal.SIGKILL)
        handle.close()
    return [h.pid for h in handles]


def _group(pid: int) -> Optional[int]:
    try:
        return os.getpgid(pid)
    except ProcessLookupError:
        return None


def run(command: List[str], tag: Optional[str] = None) -> int:
    """Run ``command`` tagged, clean up after it; return its exit code (128 + N: signal N)."""
    tag = tag or secrets.token_hex(16)
    env: Dict[str, str] = {**os.environ, TAG_VARIABLE: tag}
    child = subprocess.Popen(command, env=env)
    received: List[int] = []

    def forward(signum, frame):
        # Ctrl-C reaches the command itself when it is in our process group (the terminal
        # signals the whole group); `timeout` makes a group of its own, so it needs it passed on
        received.append(signum)
        if len(received) > 1:
            child.send_signal(signal.SIGKILL)
        elif signum != signal.SIGINT or _group(child.pid) != os.getpgrp():
            child.send_signal(signum)

    previous = {sig: signal.signal(sig, forward) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        code = child.wait()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        kill_tagged(tag)
    return 128 - code if code < 0 else code


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--kill', metavar='TAG',
                        help='only stop the processes tagged TAG (no command)')
    parser.add_argument('command', nargs=argparse.REMAINDER, help='the command to run')
    options = parser.parse_args(argv)
    if options.kill:
        if options.command:
            parser.error('--kill takes no command')
        kill_tagged(options.kill)
        return 0
    command = options.command[1:] if options.command[:1] == ['--'] else options.command
    if not command:
        parser.error('no command given')
    return run(command)


if __name__ == '__main__':
    sys.exit(main())
