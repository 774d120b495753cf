# Parameters of the RRP inverse-kinematics node (executable rrp_ik_node, node name rrp_ik). SI
# units: metres and radians. Start with:
#   rrp_ik_node --ros-args --params-file config/rrp_ik.yaml
# Generated from the declarations: python -m kinodyn.tools.parameter_docs --write

# "/**" matches the node in any namespace; a node-specific section ("/**/rrp_ik") would win over
# command-line -p values, which rcl treats as "/**" too, so there is none.
/**:
  ros__parameters:
    # Length of link 1 [m]. Valid: > 0, finite.
    a1: 1.0
    # Names of the joints theta1, theta2 (revolute) and d3 (prismatic), in that order, used in
    # answers and looked up in joint states. Valid: 3 distinct non-empty names.
    joint_names: [theta1, theta2, d3]
    # Inclusive [lower, upper] limits of theta1 [rad]; an angle is within them when some
    # 2*pi-equivalent of it is. Valid: finite, lower <= upper.
    theta1_limits: [-3.141592653589793, 3.141592653589793]
    # Inclusive [lower, upper] limits of theta2 [rad], as for theta1. Valid: finite, lower <=
    # upper.
    theta2_limits: [-3.141592653589793, 3.141592653589793]
    # Inclusive [lower, upper] limits of the prismatic joint d3 [m]. Valid: finite, lower <= upper.
    d3_limits: [0.0, 2.0]
    # Relative tolerance: the two branches coincide (workspace boundary) when |a1^2 - h^2| <=
    # tolerance * a1^2. Valid: in [0, 1).
    singularity_tolerance: 1.0e-09
    # The URDF of the arm, as robot_state_publisher and MoveIt take it. When not empty, the arm
    # comes from it and a1, theta1_limits, theta2_limits, d3_limits, joint_names show the values
    # read from it (a change of them is then refused); empty: the arm comes from those parameters.
    # Valid: empty, or a URDF of this arm (joints recognised by their place, type and axis).
    robot_description: ''
    # Period of the node's status on /diagnostics (diagnostic_msgs/DiagnosticArray) [s]; 0 switches
    # it off. Valid: >= 0, finite. Read-only (start-up only).
    diagnostics_period: 1.0
    # The most poses one solve_ik_batch call may hold; a call with more is refused (success false,
    # the reason in message) before anything is solved. Valid: integer in [1, 10^8].
    max_batch_poses: 1000000
