# SPDX-License-Identifier: Apache-2.0
"""The QoS profiles of kinodyn's topics, written once for the nodes, the CLI and the tests."""
import copy

from kinodyn.ros.parameters import InvalidParameters
from rclpy.exceptions import ParameterException
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSPolicyKind, QoSProfile,
                       ReliabilityPolicy)
from rclpy.qos_overriding_options import QoSOverridingOptions

# Joint states in, efforts, terms and commands out: reliable, keep last 10, volatile (the ROS
# default profile, what joint_state_broadcaster publishes with).
TOPIC_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)

# The dynamics nodes' joint_states in: the same, keep last 100. Every state counts (q̈ is a
# difference of consecutive states), and 100 states are 0.1 s at 1 kHz during which the node may
# be off the CPU (a neighbour's start-up, discovery) without losing one: with 10, the closed loop
# urdf_sim -> urdf_dynamics at 1 kHz lost 12-30 states in some runs on a loaded machine, with
# 100 none (BENCHMARKS.md, section 8). Overridable like every endpoint.
JOINT_STATES_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)

# Every node publisher and subscription takes these: reliability, history, depth and durability
# can then be overridden from the parameters, as in robot_state_publisher (whose default set,
# with_default_policies, lacks durability), e.g.
#   qos_overrides./joint_states.subscription.reliability: best_effort
OVERRIDES = QoSOverridingOptions([QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH,
                                  QoSPolicyKind.RELIABILITY, QoSPolicyKind.DURABILITY])


def _endpoint(create, topic: str):
    """
    Return ``create()``; an override rclpy cannot apply is InvalidParameters (exit 2).

    rclpy raises whatever its conversion meets for a bad ``qos_overrides.<topic>...`` value
    (measured: RCLError for depth -1, TypeError for a depth beyond 2^32, KeyError for an
    unknown history, InvalidParameterTypeException for a depth of 1.5).
    """
    try:
        return create()
    except (RuntimeError, TypeError, KeyError, ValueError,
            ParameterException) as exc:         # noqa: B902 - all of rclpy's kinds
        raise InvalidParameters(f'the endpoint {topic!r} cannot be created with its QoS '
                                f'(check its qos_overrides parameters): '
                                f'{type(exc).__name__}: {str(exc)[:300]}') from None


# A copy of the profile each time: rclpy 7.1.6 writes the overridden policies into the profile
# object it is given, so a shared profile would carry one node's override over to every
# endpoint created after it in the process (measured: a best-effort override leaked into the
# next node).
def create_publisher(node, msg_type, topic: str, profile: QoSProfile = TOPIC_QOS):
    """Create a node's publisher with ``profile`` and the QoS overrides (OVERRIDES)."""
    return _endpoint(lambda: node.create_publisher(msg_type, topic, copy.copy(profile),
                                                   qos_overriding_options=OVERRIDES), topic)


def create_subscription(node, msg_type, topic: str, callback,
                        profile: QoSProfile = TOPIC_QOS, raw: bool = False):
    """
    Create a node's subscription with ``profile`` and the QoS overrides (OVERRIDES).

    ``raw``: the callback receives the serialized message (bytes), as rclpy's ``raw``.
    """
    return _endpoint(lambda: node.create_subscription(
        msg_type, topic, callback, copy.copy(profile), qos_overriding_options=OVERRIDES,
        raw=raw), topic)


# /clock of the simulator: the latest time only (rclpy's time source takes it best-effort,
# keep last 1; a reliable publisher serves both kinds of subscriber).
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)

# Service clients: reliable, KEEP_ALL. Fast DDS has one reply writer per service and delivers
# every response to every client's response reader, which keeps only its own; a client with
# rclpy's default keep-last-10 history that falls ~10 responses behind other clients' traffic
# evicts its own answer, which then never arrives (measured: 0.03-0.36 % of calls with four
# busy clients; none with KEEP_ALL). Create your own clients with this profile too.
SERVICE_CLIENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                                reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)

# The server side of the services with small answers (rrp_ik's solve_ik and compute_fk):
# reliable, keep last 1000, the depth of rclpy's own parameter services. The one reply writer
# delivers every answer to every client and keeps the last `depth` of them; with rclpy's
# default of 10, a client process slow to acknowledge (a loaded machine) while the node
# answered another client at ~300/s lost its answer (one call in each of 3 runs of the
# benchmark's probe during a 10^6-pose batch; none in two runs with a deep history). Not for
# services whose answers are large (solve_ik_batch, compute_trajectory_efforts): each kept
# answer is memory.
SERVICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
