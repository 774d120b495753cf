# Parameters of the RRP inverse-kinematics node (executable rrp_ik_node, node name rrp_ik).
# SI units: metres and radians. Start with:
#   rrp_ik_node --ros-args --params-file config/rrp_ik.yaml
# "/**/rrp_ik" matches the node in any namespace.
/**/rrp_ik:
  ros__parameters:
    a1: 1.0                                   # length of link 1 [m], > 0
    joint_names: [theta1, theta2, d3]         # names of theta1, theta2, d3, in that order
    theta1_limits: [-3.141592653589793, 3.141592653589793]   # [lower, upper] rad, inclusive
    theta2_limits: [-3.141592653589793, 3.141592653589793]   # [lower, upper] rad, inclusive
    d3_limits: [0.0, 2.0]                     # [lower, upper] m, inclusive
    singularity_tolerance: 1.0e-9             # relative tolerance on a1^2 - h^2, in [0, 1)
