# SPDX-License-Identifier: Apache-2.0
"""
Declared, validated ROS parameters shared by the kinodyn nodes.

Each node lists its parameters once (:class:`ParameterSpec`: name, default, description, range,
read-only) and gives a ``build`` function that turns their values into a math-core model,
raising ValueError with a reason when the values do not describe a valid robot. rclpy enforces
the descriptors (type, range, read-only); ``build`` makes the strict and cross-parameter checks.
The same checks guard start-up and every run-time change. The parameter tables of the nodes'
pages in docs/ and the comments of config/*.yaml are generated from these lists
(:mod:`kinodyn.tools.parameter_docs`).
"""
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, Generic, NamedTuple, Optional, Sequence, Tuple, TypeVar

from kinodyn.core.reasons import shown_item
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import (InvalidParameterValueException, ParameterException,
                              ParameterUninitializedException)
from rclpy.node import Node
from rclpy.parameter import Parameter
import yaml

Model = TypeVar('Model')


@dataclass(frozen=True)
class ParameterSpec:
    """
    One declared parameter; its default fixes its type (SI units in the description).

    value_range: inclusive (from, to) of a double or an integer parameter (its default's
        type), shown by ``ros2 param describe`` and enforced by rclpy (an open bound such as
        "> 0" is then enforced by ``build``).
    read_only: the value matters only at start-up; rclpy refuses a run-time change.
    value_type: the type, for a default that does not say it (rclpy reads ``[]`` as a byte
        array): e.g. ``Parameter.Type.STRING_ARRAY``.
    required: the default (e.g. an empty robot description) is refused by ``build``: the
        value must be given; the node's page in docs/ says "(required)" instead of the default.
    """

    name: str
    default: Any
    description: str
    constraints: str = ''
    value_range: Optional[Tuple[float, float]] = None
    read_only: bool = False
    value_type: Optional[Parameter.Type] = None
    required: bool = False

    def descriptor(self, with_range: bool = True) -> ParameterDescriptor:
        """Return the ParameterDescriptor the parameter is declared with."""
        ranges, integer_ranges = [], []
        if self.value_range is not None and with_range:
            low, high = self.value_range
            if isinstance(self.default, int) and not isinstance(self.default, bool):
                integer_ranges = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
            else:
                ranges = [FloatingPointRange(from_value=float(low), to_value=float(high),
                                             step=0.0)]
        return ParameterDescriptor(description=self.description,
                                   additional_constraints=self.constraints,
                                   floating_point_range=ranges, integer_range=integer_ranges,
                                   read_only=self.read_only)


class InvalidParameters(Exception):
    """The node's parameters do not describe a valid robot; the message says why."""


ROBOT_DESCRIPTION = 'robot_description'

# The largest solve_ik_batch (rrp_ik, urdf_ik): the whole answer is built before it is sent.
MAX_BATCH_POSES = 'max_batch_poses'
MAX_BATCH_POSES_PARAMETER = ParameterSpec(
    MAX_BATCH_POSES, 1_000_000,
    'The most poses one solve_ik_batch call may hold; a call with more is refused (success '
    'false, the reason in message) before anything is solved.', 'integer in [1, 10^8]',
    value_range=(1, 100_000_000))


def too_many_poses(count: int, most: int) -> Optional[str]:
    """Return why a batch of ``count`` poses is refused under max_batch_poses ``most``, or None."""
    if count <= most:
        return None
    return (f'{count} poses is more than {MAX_BATCH_POSES} ({most}): split the batch, or raise '
            'the parameter')


def robot_description_spec(described: Sequence[str]) -> ParameterSpec:
    """Return the ``robot_description`` parameter of a node whose ``described`` come from it."""
    return ParameterSpec(
        ROBOT_DESCRIPTION, '',
        'The URDF of the arm, as robot_state_publisher and MoveIt take it. When not empty, the '
        'arm comes from it and ' + ', '.join(described) + ' show the values read from it '
        '(a change of them is then refused); empty: the arm comes from those parameters.',
        'empty, or a URDF of this arm (joints recognised by their place, type and axis)')


class Description(NamedTuple):
    """
    How a node reads its arm from ``robot_description``.

    read: URDF text -> parameter values (raises ValueError, naming the element, for a text
        that is not this arm). names: the parameters it sets, shown as read.
    """

    read: Callable[[str], Dict[str, Any]]
    names: Tuple[str, ...]


class ValidatedParameters(Generic[Model]):
    """
    Declares ``specs`` on ``node`` and keeps ``model`` built from valid values only.

    A run-time change that ``build`` refuses is rejected with its reason, and the old values
    and model stay. Raises InvalidParameters at construction when the start-up values are bad.

    With a ``description``, a non-empty ``robot_description`` parameter (which ``specs`` must
    declare) sets the described parameters: they show the values read from it, and a change
    of one of them is refused while a description is set. Setting it back to empty keeps the
    values in use and makes them writable again.
    """

    def __init__(self, node: Node, specs: Sequence[ParameterSpec],
                 build: Callable[[Dict[str, Any]], Model],
                 description: Optional[Description] = None):
        self._node = node
        self._names = [spec.name for spec in specs]
        self._build = build
        self._description = description
        self._mirroring = False             # setting the described parameters ourselves
        out_of_range = None
        for spec in specs:
            try:
                if spec.value_type is not None:
                    self._declare_typed(spec)
                else:
                    node.declare_parameter(spec.name, spec.default, spec.descriptor())
            except InvalidParameterValueException as exc:
                # A start-up value outside its range: declared without the range so that
                # build() can say why in the robot's terms (rclpy's reason is the fallback).
                out_of_range = str(exc)
                node.declare_parameter(spec.name, spec.default, spec.descriptor(False))
            except ParameterException as exc:   # e.g. a wrong type
                raise InvalidParameters(str(exc)) from exc
        try:
            described = self._described(self.values())
            self.model: Model = build({**self.values(), **described})
        except ValueError as exc:
            raise InvalidParameters(str(exc)) from exc
        if out_of_range is not None:
            raise InvalidParameters(out_of_range)
        self._mirror(described)
        # Validate before the change is applied; rebuild only once it has been applied, so a
        # change refused by any other callback never reaches the model.
        node.add_on_set_parameters_callback(self._check_change)
        node.add_post_set_parameters_callback(self._apply_change)

    def _declare_typed(self, spec: ParameterSpec) -> None:
        """Declare a parameter of ``spec.value_type``: given a value, or else the default."""
        descriptor = spec.descriptor()
        # A read-only parameter cannot be set to its default after the declaration: it is
        # declared writable and made read-only once it has its value.
        descriptor.read_only = False
        self._node.declare_parameter(spec.name, spec.value_type, descriptor)
        try:
            self._node.get_parameter(spec.name)
        except ParameterUninitializedException:      # no value given: the default
            self._node.set_parameters([Parameter(spec.name, spec.value_type, spec.default)])
        if spec.read_only:
            descriptor = spec.descriptor()
            descriptor.type = spec.value_type.value
            self._node.set_descriptor(spec.name, descriptor)

    def values(self) -> Dict[str, Any]:
        """Return the current values of the declared parameters, by name."""
        return {name: self._node.get_parameter(name).value for name in self._names}

    def _described(self, values: Dict[str, Any]) -> Dict[str, Any]:
        """Return the values the description in ``values`` sets ({} when there is none)."""
        if self._description is None or not values.get(ROBOT_DESCRIPTION):
            return {}
        read = self._description.read(values[ROBOT_DESCRIPTION])
        return {name: read[name] for name in self._description.names}

    def _mirror(self, described: Dict[str, Any]) -> None:
        """Set the described parameters to the values read (our own change: not checked)."""
        if described:
            self._mirroring = True
            try:
                self._node.set_parameters([Parameter(name, value=value)
                                           for name, value in described.items()])
            finally:
                self._mirroring = False

    def _check_change(self, parameters) -> SetParametersResult:
        if self._mirroring:
            return SetParametersResult(successful=True)
        values = self.values()
        changes = {p.name: p.value for p in parameters if p.name in values}
        values.update(changes)
        try:
            if self._description is not None and values.get(ROBOT_DESCRIPTION):
                fixed = sorted(set(changes) & set(self._description.names))
                if fixed:
                    raise ValueError(
                        f'{", ".join(fixed)} come(s) from robot_description while one is set; '
                        'set robot_description to an empty string first')
            self._build({**values, **self._described(values)})
        except ValueError as exc:
            self._node.get_logger().warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_change(self, parameters) -> None:
        if self._mirroring or not any(p.name in self._names for p in parameters):
            return
        if any(p.name == ROBOT_DESCRIPTION for p in parameters):
            self._mirror(self._described(self.values()))
        self.model = self._build(self.values())
        self._node.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name}=<{len(p.value)} characters>' if p.name == ROBOT_DESCRIPTION
            else f'{p.name}={shown_item(p.value)}' for p in parameters))


def read_parameter_file(path, node_name: str) -> Dict[str, Any]:
    """
    Return the parameter values a node named ``node_name`` gets from a parameter file.

    The sections that apply to the node in any namespace are merged as rcl merges them:
    ``/**`` first, then the node's own (``/**/NAME``, ``NAME`` or ``/NAME``). Read with PyYAML,
    as rcl reads the YAML types: rclpy's ``parameter_dict_from_yaml_file`` re-parses each
    value's ``str()``, which turns 1e-09 and -inf into strings. Raises ValueError when the file
    is not a ROS parameter file.
    """
    document = yaml.safe_load(Path(path).read_text())
    if not isinstance(document, dict):
        raise ValueError(f'{path} is not a ROS parameter file')
    values = {}
    for key in ('/**', f'/**/{node_name}', node_name, f'/{node_name}'):
        section = document.get(key)
        if section is None:
            continue
        if not isinstance(section, dict) or not isinstance(
                section.get('ros__parameters', {}), dict):
            raise ValueError(f'{path}: section {key} has no ros__parameters mapping')
        values.update(section.get('ros__parameters') or {})
    return values
