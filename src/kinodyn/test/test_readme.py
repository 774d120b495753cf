# SPDX-License-Identifier: Apache-2.0
"""
README.md's quick start, run as written: each command block, and what it prints.

The README marks its blocks with HTML comments (invisible on GitHub) and this test reads them:

- ``<!-- quickstart: every terminal -->`` before the block that every new terminal runs first
  (``. tools/env.sh``): it is run before each of the blocks below, in its own shell;
- ``<!-- quickstart NAME: start -->`` before a command that keeps running (a node): started in
  its own session, it must print its output block; it is stopped as Ctrl-C in its terminal
  would stop it (SIGINT to its process group) when scenario NAME ends, and must exit with 0;
- ``<!-- quickstart NAME: run -->`` before a command that ends: it must exit with 0 and print
  its output block;
- ``<!-- quickstart NAME: output -->`` before the expected output of the command block above.

Each line of an output block must match a line of what the command printed (stdout and stderr,
runs of spaces counted as one), in order, with lines in between allowed; ``...`` in a line
stands for any text. The blocks of one NAME form a scenario, run in the README's order; a new
scenario is a new set of blocks in the README, nothing to change here. DDS stays isolated by
conftest.py's domain, which every block's shell inherits.
"""
from pathlib import Path
import re
import subprocess
import time
from typing import List, NamedTuple, Optional

from kinodyn.tools.processes import NodeProcess
from markdown_text import README, WORKSPACE
import pytest

MARKER = re.compile(r'^<!-- quickstart(?: (?P<scenario>[\w-]+))?: (?P<kind>[\w ]+) -->\n+'
                    r'(?P<fence>```|~~~)[\w+-]*\n(?P<body>.*?)^(?P=fence)[ \t]*$',
                    re.MULTILINE | re.DOTALL)
READY_TIMEOUT = 40.0        # a node's imports and start-up, on a loaded machine
RUN_TIMEOUT = 40.0          # a command: DDS discovery, the call


class Step(NamedTuple):
    """A command block of the quick start and the output block that follows it."""

    kind: str               # 'start' or 'run'
    command: str
    output: str
    line: int


def blocks(text: str):
    """Return the marked blocks of ``text``: (scenario or None, kind, body, line)."""
    return [(m.group('scenario'), m.group('kind'), m.group('body'),
             text.count('\n', 0, m.start()) + 1) for m in MARKER.finditer(text)]


def read_quick_start(text: str):
    """Return the every-terminal block and the scenarios {NAME: [Step, ...]} of ``text``."""
    prelude, scenarios, pending = None, {}, {}
    for scenario, kind, body, line in blocks(text):
        where = f'README.md line {line}'
        if scenario is None:
            assert kind == 'every terminal' and prelude is None, f'{where}: {kind!r}'
            prelude = body
        elif kind in ('start', 'run'):
            assert scenario not in pending, f'{where}: the block above has no output block'
            pending[scenario] = (kind, body, line)
        else:
            assert kind == 'output' and scenario in pending, f'{where}: output of what?'
            kind, command, start = pending.pop(scenario)
            scenarios.setdefault(scenario, []).append(Step(kind, command, body, start))
    assert not pending, f'command blocks without an output block: {pending}'
    assert prelude is not None, 'no <!-- quickstart: every terminal --> block'
    return prelude, scenarios


PRELUDE, SCENARIOS = read_quick_start(README.read_text())


def missing_line(expected: str, output: str) -> Optional[str]:
    """Return the first line of ``expected`` that ``output`` lacks (in order), or None."""
    lines = [' '.join(line.split()) for line in output.splitlines()]
    position = 0
    for want in expected.splitlines():
        want = ' '.join(want.split())
        if want in ('', '...'):
            continue
        pattern = re.compile('.*'.join(map(re.escape, want.split('...'))))
        found = next((i for i in range(position, len(lines)) if pattern.fullmatch(lines[i])),
                     None)
        if found is None:
            return want
        position = found + 1
    return None


class Terminal(NodeProcess):
    """A block run as a terminal in the workspace root runs it, in a session of its own."""

    def __init__(self, command: str, log_path: Path):
        self.argv = ['bash', '-c', PRELUDE + command]
        self.log_path = str(log_path)
        self._log = open(log_path, 'wb')
        self.process = subprocess.Popen(self.argv, cwd=WORKSPACE, stdin=subprocess.DEVNULL,
                                        stdout=self._log, stderr=subprocess.STDOUT,
                                        start_new_session=True)


def wait_for_output(terminal: Terminal, step: Step) -> None:
    """Wait until a started command has printed its output block (it must keep running)."""
    deadline = time.monotonic() + READY_TIMEOUT
    while missing_line(step.output, terminal.output()) is not None:
        assert terminal.poll() is None, (
            f'README.md line {step.line}: exited {terminal.poll()}:\n{terminal.output()}')
        assert time.monotonic() < deadline, (
            f'README.md line {step.line}: not printed within {READY_TIMEOUT} s: '
            f'{missing_line(step.output, terminal.output())!r}\n{terminal.output()}')
        time.sleep(0.1)


def test_the_quick_start_has_its_scenarios():
    """The README's blocks are found (a typo in a marker would drop a block silently)."""
    assert PRELUDE.split() == ['.', 'tools/env.sh']
    assert {'rrp_ik', 'urdf_ik', 'urdf_dynamics', 'gravity'} <= set(SCENARIOS)
    marked = README.read_text().count('<!-- quickstart')
    assert marked == len(blocks(README.read_text()))
    assert marked == 1 + sum(2 * len(steps) for steps in SCENARIOS.values())


@pytest.mark.timeout(150)
@pytest.mark.parametrize('scenario', sorted(SCENARIOS))
def test_quick_start_runs_as_written(tmp_path, scenario):
    started: List[Terminal] = []
    try:
        for number, step in enumerate(SCENARIOS[scenario]):
            terminal = Terminal(step.command, tmp_path / f'{number}-{step.kind}.log')
            if step.kind == 'start':
                started.append(terminal)
                wait_for_output(terminal, step)
                continue
            code = terminal.wait(RUN_TIMEOUT)
            terminal.stop(timeout=5.0)
            output = terminal.output()
            assert code == 0, f'README.md line {step.line}: exit code {code}:\n{output}'
            missing = missing_line(step.output, output)
            assert missing is None, (
                f'README.md line {step.line}: {missing!r} not printed; it printed:\n{output}')
    finally:
        codes = [terminal.stop(timeout=15.0) for terminal in reversed(started)]
    assert codes == [0] * len(started), [t.output() for t in started]


def test_output_lines_match_in_order_with_ellipses():
    printed = 'header\nG(q)     +8.9e-15 N, +19.62 N\nx  y\nlast\n'
    assert missing_line('G(q) ... N, +19.62 N\n...\nlast', printed) is None
    assert missing_line('last\nheader', printed) == 'header'            # order counts
    assert missing_line('G(q) ... N, +19.63 N', printed) == 'G(q) ... N, +19.63 N'
    assert missing_line('x y', printed) is None and missing_line('x', printed) == 'x'
