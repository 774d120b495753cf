# SPDX-License-Identifier: Apache-2.0
"""The parameter declarations: README tables and config/ generated from them, descriptors."""
import math
from pathlib import Path

from helpers import set_parameters
from kinodyn import parameter_docs
from kinodyn.parameters import read_parameter_file
from kinodyn.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.ppr_parameters import DYNAMICS_PARAMETERS, SIM_PARAMETERS
from kinodyn.ppr_sim_node import PPRSimNode
from kinodyn.rrp_ik_node import RRPIKNode
from kinodyn.rrp_parameters import PARAMETERS as IK_PARAMETERS
import pytest
from rcl_interfaces.msg import ParameterType

WORKSPACE = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize('path', sorted(parameter_docs.generated(WORKSPACE)), ids=str)
def test_generated_files_are_up_to_date(path):
    """README.md and config/*.yaml: python -m kinodyn.parameter_docs --write regenerates them."""
    assert path.read_text() == parameter_docs.generated(WORKSPACE)[path]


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
