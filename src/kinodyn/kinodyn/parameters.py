"""Declared, validated ROS parameters shared by the kinodyn nodes.

Each node lists its parameters once (name, default, description) and gives a ``build`` function
that turns their values into a math-core model, raising ValueError with a reason when the values
do not describe a valid robot. The same check guards start-up and every run-time change.
"""
from dataclasses import dataclass
from typing import Any, Callable, Dict, Generic, Sequence, TypeVar

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node

Model = TypeVar('Model')


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter: its default fixes its type (SI units in the description)."""

    name: str
    default: Any
    description: str
    constraints: str = ''


class InvalidParameters(Exception):
    """The node's parameters do not describe a valid robot; the message says why."""


class ValidatedParameters(Generic[Model]):
    """Declares ``specs`` on ``node`` and keeps ``model`` built from valid values only.

    A run-time change that ``build`` refuses is rejected with its reason, and the old values
    and model stay. Raises InvalidParameters at construction when the start-up values are bad.
    """

    def __init__(self, node: Node, specs: Sequence[ParameterSpec],
                 build: Callable[[Dict[str, Any]], Model]):
        self._node = node
        self._names = [spec.name for spec in specs]
        self._build = build
        try:
            node.declare_parameters('', [
                (spec.name, spec.default,
                 ParameterDescriptor(description=spec.description,
                                     additional_constraints=spec.constraints))
                for spec in specs])
        except ParameterException as exc:   # e.g. an integer given where a double is declared
            raise InvalidParameters(str(exc)) from exc
        try:
            self.model: Model = build(self.values())
        except ValueError as exc:
            raise InvalidParameters(str(exc)) from exc
        # Validate before the change is applied; rebuild only once it has been applied, so a
        # change refused by any other callback never reaches the model.
        node.add_on_set_parameters_callback(self._check_change)
        node.add_post_set_parameters_callback(self._apply_change)

    def values(self) -> Dict[str, Any]:
        """The current values of the declared parameters, by name."""
        return {name: self._node.get_parameter(name).value for name in self._names}

    def _check_change(self, parameters) -> SetParametersResult:
        values = self.values()
        values.update((p.name, p.value) for p in parameters if p.name in values)
        try:
            self._build(values)
        except ValueError as exc:
            self._node.get_logger().warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_change(self, parameters) -> None:
        if any(p.name in self._names for p in parameters):
            self.model = self._build(self.values())
            self._node.get_logger().info(
                'parameters changed: ' + ', '.join(f'{p.name}={p.value}' for p in parameters))
