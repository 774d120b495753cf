# SPDX-License-Identifier: Apache-2.0
"""The parameter declarations: docs/ tables and config/ generated from them, descriptors."""
import math
from pathlib import Path
import re

from helpers import set_parameters
from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.nodes.ppr_parameters import DYNAMICS_PARAMETERS, SIM_PARAMETERS
from kinodyn.nodes.ppr_sim_node import PPRSimNode
from kinodyn.nodes.rrp_ik_node import RRPIKNode
from kinodyn.nodes.rrp_parameters import PARAMETERS as IK_PARAMETERS
from kinodyn.ros.parameters import read_parameter_file
from kinodyn.tools import parameter_docs
from markdown_text import pages, without_code
import pytest
from rcl_interfaces.msg import ParameterType

WORKSPACE = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize('path', sorted(parameter_docs.generated(WORKSPACE)), ids=str)
def test_generated_files_are_up_to_date(path):
    """docs/ pages, config/*.yaml: `python -m kinodyn.tools.parameter_docs --write` writes them."""
    assert path.read_text() == parameter_docs.generated(WORKSPACE)[path]


def test_every_table_is_in_its_page_and_only_there():
    """Each generated table sits in the page PAGES names, and no page holds a stale copy."""
    assert set(parameter_docs.PAGES) == set(parameter_docs.TABLES)
    found = {}
    for path in pages():
        for name in re.findall(r'<!-- parameters (\S+) -->', without_code(path.read_text())):
            found.setdefault(name, []).append(path.relative_to(WORKSPACE).as_posix())
    assert found == {name: [page] for name, page in parameter_docs.PAGES.items()}


def test_a_table_without_a_page_is_named(monkeypatch):
    monkeypatch.setitem(parameter_docs.TABLES, 'new_node', IK_PARAMETERS)
    with pytest.raises(ValueError, match="'new_node' has no page: add it to PAGES"):
        parameter_docs.generated(WORKSPACE)


def test_the_check_fails_while_a_page_is_stale(tmp_path):
    """``python -m kinodyn.tools.parameter_docs`` exits 1 on a stale table and --write mends it."""
    for path in parameter_docs.generated(WORKSPACE):
        copy = tmp_path / path.relative_to(WORKSPACE)
        copy.parent.mkdir(parents=True, exist_ok=True)
        copy.write_text(path.read_text())
    page = tmp_path / parameter_docs.PAGES['rrp_ik']
    page.write_text(page.read_text().replace('| `a1` | 1.0 |', '| `a1` | 2.0 |'))
    assert parameter_docs.main(['--root', str(tmp_path)]) == 1
    assert parameter_docs.main(['--root', str(tmp_path), '--write']) == 0
    assert '| `a1` | 1.0 |' in page.read_text()
    assert parameter_docs.main(['--root', str(tmp_path)]) == 0


@pytest.mark.parametrize('value', [0.0, -0.0, 1e-9, 1e-300, 2.5, -3.141592653589793, 1e20,
                                   math.inf, -math.inf, [1e-9, -math.inf, 0.5]])
def test_yaml_values_read_back_with_their_type(tmp_path, value):
    path = tmp_path / 'p.yaml'
    path.write_text(f'/**:\n  ros__parameters:\n    x: {parameter_docs.yaml_value(value)}\n')
    assert read_parameter_file(path, 'any')['x'] == value
    assert type(read_parameter_file(path, 'any')['x']) is type(value)


@pytest.mark.parametrize('make_node, specs', [(RRPIKNode, IK_PARAMETERS),
                                              (PPRDynamicsNode, DYNAMICS_PARAMETERS),
                                              (PPRSimNode, SIM_PARAMETERS)])
def test_nodes_declare_ranges_and_read_only(ros_context, make_node, specs):
    node = make_node(context=ros_context)
    try:
        for spec in specs:
            descriptor = node.describe_parameter(spec.name)
            assert descriptor.description == spec.description
            assert descriptor.read_only == spec.read_only
            if spec.value_range is None:
                assert list(descriptor.floating_point_range) == []
                assert list(descriptor.integer_range) == []
            elif descriptor.type == ParameterType.PARAMETER_INTEGER:
                (declared,) = descriptor.integer_range
                assert (declared.from_value, declared.to_value) == spec.value_range
                assert list(descriptor.floating_point_range) == []
            else:
                (declared,) = descriptor.floating_point_range
                assert (declared.from_value, declared.to_value) == spec.value_range
                assert descriptor.type == ParameterType.PARAMETER_DOUBLE
    finally:
        node.destroy_node()


def test_read_only_parameters_refuse_run_time_changes(executor, ros_context):
    node = PPRSimNode(context=ros_context)
    executor.add_node(node)
    for spec in SIM_PARAMETERS:
        if spec.read_only:
            (result,) = set_parameters(executor, 'ppr_sim', node, {spec.name: spec.default})
            assert not result.successful and 'read-only' in result.reason, spec.name


def test_out_of_range_changes_are_refused_with_the_range(executor, ros_context):
    node = RRPIKNode(context=ros_context)
    executor.add_node(node)
    (result,) = set_parameters(executor, 'rrp_ik', node, {'singularity_tolerance': 2.0})
    assert not result.successful and 'out of range' in result.reason
    assert node.get_parameter('singularity_tolerance').value == 1e-9
