# SPDX-License-Identifier: Apache-2.0
"""Helpers for tests that talk to nodes through real ROS 2 services and topics."""
import math
from pathlib import Path
import time

from kinodyn.core import ppr, rrp
from kinodyn.ros.parameters import read_parameter_file
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
import numpy as np
import pinocchio as pin
import rclpy

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'
IK_CONFIG = CONFIG_DIR / 'rrp_ik.yaml'
DYNAMICS_CONFIG = CONFIG_DIR / 'ppr_dynamics.yaml'


def config_arm(**overrides) -> rrp.RRPArm:
    """Return the arm config/rrp_ik.yaml gives rrp_ik, with ``overrides`` (parameter values)."""
    return rrp.RRPArm.from_parameters({**read_parameter_file(IK_CONFIG, 'rrp_ik'), **overrides})


def declared_ppr_params() -> ppr.PPRParams:
    """Return the PPR parameters the nodes declare as defaults."""
    from kinodyn.nodes.ppr_parameters import ARM_PARAMETERS
    return ppr.PPRParams.from_parameters({spec.name: spec.default for spec in ARM_PARAMETERS})


def config_ppr_params(node: str = 'ppr_dynamics') -> ppr.PPRParams:
    """Return the PPR parameters config/ppr_dynamics.yaml gives ``node``."""
    return ppr.PPRParams.from_parameters(read_parameter_file(DYNAMICS_CONFIG, node))


def call(executor, client, request, timeout: float = 10.0):
    """Call a service through ``executor`` and return the response (fails after ``timeout`` s)."""
    assert client.wait_for_service(timeout_sec=timeout), f'{client.srv_name} not available'
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    assert future.done(), f'no response from {client.srv_name} within {timeout} s'
    return future.result()


def first_call(executor, client, request, timeout: float = 30.0, resend: float = 2.0):
    """
    Call a server in another process first: the request sent again every ``resend`` s.

    rmw_fastrtps waits at most 100 ms for the client's response reader to match before it sends
    a response, and drops it after that: a client that found the service (its request writer
    matched) can lose the first answer while discovery is slow (a loaded machine). For
    idempotent requests only. Fails after ``timeout`` s.
    """
    assert client.wait_for_service(timeout_sec=timeout), f'{client.srv_name} not available'
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        future = client.call_async(request)
        executor.spin_until_future_complete(
            future, timeout_sec=min(resend, max(0.0, deadline - time.monotonic())))
        if future.done():
            return future.result()
    raise AssertionError(f'no response from {client.srv_name} within {timeout} s')


def exit_of(process, timeout: float = 30.0):
    """Return (exit code or None, output) of a NodeProcess, stopped after ``timeout`` [s]."""
    try:
        code = process.wait(timeout)
    finally:
        process.stop(timeout=5.0)
    return code, process.output()


def spin_until(executor, predicate, timeout: float = 10.0) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``timeout`` s pass; the last value."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.01)
    return True


def set_parameters(executor, node_name: str, client_node, parameters, timeout: float = 10.0):
    """Set parameters through the node's parameter service, as ``ros2 param set`` does."""
    from rcl_interfaces.srv import SetParameters
    client = client_node.create_client(SetParameters, f'/{node_name}/set_parameters',
                                       qos_profile=SERVICE_CLIENT_QOS)
    try:
        request = SetParameters.Request(
            parameters=[rclpy.parameter.Parameter(n, value=v).to_parameter_msg()
                        for n, v in parameters.items()])
        return call(executor, client, request, timeout).results
    finally:
        client_node.destroy_client(client)


def stamp_ns(stamp) -> int:
    """Return a builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Sinusoid:
    """
    The test trajectory, with every time derivative in closed form.

    q_j(t) = A_j sin(w_j t + phi_j) + c_j (d1, d2 [m], theta3 [rad]).
    """

    A = np.array([0.2, 0.15, 1.0])
    W = np.array([3.0, 4.0, 5.0])
    PHI = np.array([0.3, -1.1, 2.0])
    C = np.array([0.5, -0.2, 0.1])

    @classmethod
    def at(cls, t, order=0):
        """Return the order-th time derivative of q at t [s]."""
        return (cls.A * cls.W**order * np.sin(cls.W * t + cls.PHI + order * math.pi / 2)
                + (cls.C if order == 0 else 0.0))

    @classmethod
    def bound(cls, order):
        """Return the max over t of |d^order q / dt^order|, per joint."""
        return cls.A * cls.W**order


# --- Pinocchio, called directly (the oracle): joint values by name <-> its vectors ----------

def configuration(model, names, q):
    """Return Pinocchio's q for joint values by name (a continuous joint: cos, sin)."""
    config = pin.neutral(model)
    for name, value in zip(names, q):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            config[joint.idx_q:joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            config[joint.idx_q] = value
    return config


def tangent(model, names, values):
    """Return a velocity-like vector in Pinocchio's order (and the order back)."""
    out = np.zeros(model.nv)
    for name, value in zip(names, values):
        out[model.joints[model.getJointId(name)].idx_v] = value
    return out


def in_order(model, names, vector):
    """Return the entries of a Pinocchio velocity-like vector for the joints ``names``."""
    return np.array([vector[model.joints[model.getJointId(n)].idx_v] for n in names])
