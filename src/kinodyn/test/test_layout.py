# SPDX-License-Identifier: Apache-2.0
"""
Module hygiene: what the cores import, private rclpy, paths outside, examples.

The math cores import no ROS, nothing outside rclpy_compat uses rclpy's private API, nothing
points outside the repository, and the core examples run (doctest).
"""
import ast
import doctest
import importlib
from pathlib import Path
import re
import subprocess

import kinodyn
import pytest

PACKAGE = Path(kinodyn.__file__).resolve().parent
SOURCE_PACKAGE = Path(__file__).resolve().parents[1] / 'kinodyn'
WORKSPACE = Path(__file__).resolve().parents[3]

# Pure Python over numpy (matplotlib, imported only to draw; Pinocchio for rigid_body): usable
# without a middleware.
CORE_MODULES = ('chain_ik', 'demo_motion', 'estimation', 'formatting', 'loss', 'plot', 'ppr',
                'reasons', 'rigid_body', 'rrp', 'simulation', 'urdf')
# The ROS side: nodes, their helpers, and the tools that talk to nodes.
ROS_MODULES = ('cli', 'demo', 'diagnostics', 'dynamics_node', 'entry_points', 'executors',
               'joint_states', 'node_main', 'parameter_docs', 'parameters', 'ppr_dynamics_node',
               'ppr_parameters', 'ppr_sim_node', 'processes', 'qos', 'rclpy_compat',
               'ros_client', 'rrp_ik_node', 'rrp_parameters', 'sim_node', 'stop_signals',
               'urdf_dynamics_node', 'urdf_ik_node', 'urdf_ik_parameters', 'urdf_parameters',
               'urdf_sim_node')
ALLOWED_IN_CORES = {'math', 'sys', 'dataclasses', 'enum', 'functools', 'typing', 'textwrap',
                    'numpy', 'matplotlib', 'pinocchio', 'xml', 'kinodyn', 'csv', 'io', 'operator',
                    'eaik'}


def imported_modules(path: Path):
    """Return the modules a source file imports, as dotted names."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            names.add(node.module)
            if node.module == 'kinodyn':
                names.update(f'kinodyn.{alias.name}' for alias in node.names)
    return names


def test_every_module_is_classified():
    modules = {p.stem for p in SOURCE_PACKAGE.glob('*.py')} - {'__init__'}
    assert modules == set(CORE_MODULES) | set(ROS_MODULES)
    assert not set(CORE_MODULES) & set(ROS_MODULES)


@pytest.mark.parametrize('core', CORE_MODULES)
def test_cores_import_no_ros(core):
    imported = imported_modules(SOURCE_PACKAGE / f'{core}.py')
    assert {name.split('.')[0] for name in imported} <= ALLOWED_IN_CORES, imported
    own = {name.split('.')[1] for name in imported if name.startswith('kinodyn.')}
    assert own <= set(CORE_MODULES), own


def test_only_the_compatibility_module_touches_private_rclpy():
    private = re.compile(r'\.handle\.take_message|Unable to convert call argument|'
                         r'rclpy\.impl|_rclpy')
    offenders = [p.name for p in SOURCE_PACKAGE.glob('*.py')
                 if p.name != 'rclpy_compat.py' and private.search(p.read_text())]
    assert offenders == []


def test_nothing_points_outside_the_repository():
    outside_path = '..' + '/shared'        # (split, so that this file does not match itself)
    tracked = subprocess.run(['git', 'ls-files'], cwd=WORKSPACE, capture_output=True,
                             text=True, check=True).stdout.split()
    outside = [name for name in tracked if Path(WORKSPACE / name).is_file()
               and not name.endswith('.png')
               and outside_path in Path(WORKSPACE / name).read_text(errors='replace')]
    assert outside == []


@pytest.mark.parametrize('core', ('rrp', 'ppr', 'estimation', 'loss', 'reasons', 'rigid_body',
                                  'urdf'))
def test_core_examples_run(core):
    result = doctest.testmod(importlib.import_module(f'kinodyn.{core}'))
    assert result.attempted > 0 and result.failed == 0
