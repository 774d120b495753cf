# SPDX-License-Identifier: Apache-2.0
"""
Module hygiene: the role folders, what each imports, private rclpy, paths outside, examples.

The package is four folders, each a role (core: the mathematics; ros: what the nodes share;
nodes; tools), and each imports only the roles below it; the mathematics (and the tools that
only draw or format numbers) import no ROS; nothing outside rclpy_compat uses rclpy's private
API; nothing points outside the repository; and the core examples run (doctest).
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

# The package's folders, each a role, and what each may import of kinodyn: the mathematics
# (pure Python over numpy, Pinocchio and EAIK: usable without a middleware), what the nodes
# share, the nodes, and the tools that talk to nodes (the CLI, plots, the demo).
ROLES = {'core': {'core'}, 'ros': {'core', 'ros'}, 'nodes': {'core', 'ros', 'nodes'},
         'tools': {'core', 'ros', 'nodes', 'tools'}}
# Tools with no ROS either (plots and tables of numbers, the demo's motions).
PURE_TOOLS = ('tools/demo_motion', 'tools/formatting', 'tools/plot')
# The compiled core modules (C over Python's C API alone).
COMPILED_CORES = tuple(sorted(f'core/{p.stem}' for p in (SOURCE_PACKAGE / 'core').glob('*.c')))
PURE_MODULES = tuple(sorted(f'core/{p.stem}' for p in (SOURCE_PACKAGE / 'core').glob('*.py')
                            if p.stem != '__init__')) + PURE_TOOLS + COMPILED_CORES
C_HEADERS = {'Python.h', 'math.h', 'stddef.h', 'string.h'}
PACKAGES = {'kinodyn'} | {f'kinodyn.{role}' for role in ROLES}
ALLOWED_IN_CORES = {'math', 'sys', 'dataclasses', 'enum', 'functools', 'typing', 'textwrap',
                    'numpy', 'matplotlib', 'pinocchio', 'xml', 'kinodyn', 'csv', 'io', 'operator',
                    'eaik', 're'}


def imported_modules(path: Path):
    """Return the modules a source file imports, as dotted names."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module in PACKAGES:
            # from kinodyn.core import ppr: the module is kinodyn.core.ppr
            names.update(f'{node.module}.{alias.name}' for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            names.add(node.module)
    return names


def kinodyn_imports(path: Path):
    """Return the kinodyn modules a source file imports, as paths ('core/rrp')."""
    return {'/'.join(name.split('.')[1:3]) for name in imported_modules(path)
            if name.startswith('kinodyn.')}


def test_the_package_is_its_role_folders():
    top = {p.name for p in SOURCE_PACKAGE.iterdir() if p.name != '__pycache__'}
    assert top == {'__init__.py'} | set(ROLES)
    for role in ROLES:
        assert (SOURCE_PACKAGE / role / '__init__.py').is_file()
        assert not [p for p in (SOURCE_PACKAGE / role).iterdir() if p.is_dir()
                    and p.name != '__pycache__']


@pytest.mark.parametrize('role', sorted(ROLES))
def test_each_role_imports_only_what_it_may(role):
    offenders = {p.stem: sorted(other for other in kinodyn_imports(p)
                                if other.split('/')[0] not in ROLES[role])
                 for p in (SOURCE_PACKAGE / role).glob('*.py')}
    assert {name: bad for name, bad in offenders.items() if bad} == {}


@pytest.mark.parametrize('module', PURE_MODULES)
def test_cores_import_no_ros(module):
    if module in COMPILED_CORES:
        source = (SOURCE_PACKAGE / f'{module}.c').read_text()
        assert set(re.findall(r'^#include [<"]([^>"]+)[>"]', source, re.M)) <= C_HEADERS
        importlib.import_module('kinodyn.' + module.replace('/', '.'))      # (it is built)
        return
    imported = imported_modules(SOURCE_PACKAGE / f'{module}.py')
    assert {name.split('.')[0] for name in imported} <= ALLOWED_IN_CORES, imported
    own = kinodyn_imports(SOURCE_PACKAGE / f'{module}.py')
    assert own <= set(PURE_MODULES), own


def test_only_the_compatibility_module_touches_private_rclpy():
    private = re.compile(r'\.handle\.take_message|Unable to convert call argument|'
                         r'rclpy\.impl|_rclpy')
    offenders = [p.name for p in SOURCE_PACKAGE.glob('**/*.py')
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


@pytest.mark.parametrize('core', ('rrp', 'rrp_batch', 'ppr', 'estimation', 'loss', 'reasons',
                                  'rigid_body', 'urdf', 'urdf_writer'))
def test_core_examples_run(core):
    result = doctest.testmod(importlib.import_module(f'kinodyn.core.{core}'))
    assert result.attempted > 0 and result.failed == 0
