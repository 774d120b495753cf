# Parameters of the URDF dynamics node (executable urdf_dynamics_node, node name urdf_dynamics). SI
# units. robot_description (required) and joint_names (default: the model's order) are given on the
# command line or by a launch file, e.g.:
#   urdf_dynamics_node --ros-args --params-file FILE -p robot_description:="$(cat arm.urdf)"
# A description whose comments hold ": " (as xacro writes them) goes in a second --params-file
# instead (docs/urdf_ik.md, "Starting it").
# Generated from the declarations: python -m kinodyn.tools.parameter_docs --write

# "/**" matches the node in any namespace; a node-specific section ("/**/urdf_dynamics") would win
# over command-line -p values, which rcl treats as "/**" too, so there is none.
/**:
  ros__parameters:
    # Gravitational acceleration in the root link's frame [m/s^2] (REP 103: z up). Valid: 3 finite
    # values.
    gravity: [0.0, 0.0, -9.81]
    # Longest gap between the stamps of two joint states that still counts as one stream [s]; after
    # a longer gap (or a stamp that does not increase) the next state starts a new stream and has
    # no acceleration estimate. Valid: > 0, finite.
    max_dt: 0.1
    # Period of the node's status on /diagnostics (diagnostic_msgs/DiagnosticArray) [s]; 0 switches
    # it off. Valid: >= 0, finite. Read-only (start-up only).
    diagnostics_period: 1.0
