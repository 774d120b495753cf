# Parameters of the URDF inverse-kinematics node (executable urdf_ik_node, node name urdf_ik). SI
# units: metres and radians. robot_description and tip_link (both required) are given by a second
# parameter file (the comments of a URDF hold ": ", which -p name:=value cannot take) or a launch
# file, e.g.:
#   urdf_ik_node --ros-args --params-file FILE --params-file arm.yaml
# (docs/urdf_ik.md, "Starting it", writes arm.yaml)
# Generated from the declarations: python -m kinodyn.tools.parameter_docs --write

# "/**" matches the node in any namespace; a node-specific section ("/**/urdf_ik") would win over
# command-line -p values, which rcl treats as "/**" too, so there is none.
/**:
  ros__parameters:
    # The frame of the requested pose; empty: the URDF's root link. Valid: empty, or a link of the
    # URDF above tip_link.
    base_link: ''
    # For chains of more than six joints: the joints whose value the request's seed gives (IKFast's
    # free parameters); they stay in joint_names and in every solution with the seed's value. A
    # 7-joint chain with none named is refused, naming the joints that would give a closed form.
    # Valid: joints of the chain, each once.
    free_joints: []
    # How far [m, rad] an axis may be from a family's ideal geometry (parallel or meeting axes) and
    # still be solved through it; each solution is then refined on the real chain until it passes
    # the FK check (1e-9 m, 1e-9 rad). Refused (with the reason) when the idealisation is more than
    # the refinement undoes: the poses of 32 sample configurations are solved at start-up and each
    # must be found again. Valid: in [0, 0.1).
    geometry_tolerance: 0.001
    # Period of the node's status on /diagnostics (diagnostic_msgs/DiagnosticArray) [s]; 0 switches
    # it off. Valid: >= 0, finite. Read-only (start-up only).
    diagnostics_period: 1.0
    # The most poses one solve_ik_batch call may hold; a call with more is refused (success false,
    # the reason in message) before anything is solved. Valid: integer in [1, 10^8].
    max_batch_poses: 1000000
