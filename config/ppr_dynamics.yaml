# Parameters of the PPR arm's nodes: ppr_dynamics (executable ppr_dynamics_node) and the
# simulator ppr_sim (executable ppr_sim_node). SI units: kg, m, s, rad. Start with:
#   ppr_dynamics_node --ros-args --params-file config/ppr_dynamics.yaml
#   ppr_sim_node --ros-args --params-file config/ppr_dynamics.yaml
# Write floats as floats (1.0, not 1): the parameters are declared as doubles and an integer
# value is refused.

# The arm itself, one source of truth for both nodes ("/**" matches every node given this file).
/**:
  ros__parameters:
    mass_a: 2.0                               # point mass at A [kg], >= 0 (carried by d1 only)
    mass_b: 1.5                               # point mass at B [kg], > 0
    mass_c: 0.5                               # point mass at C, end of link 3 [kg], > 0
    a3: 0.4                                   # length of link 3, B to C [m], > 0
    gravity: 9.81                             # g [m/s^2], acting along -Y0
    joint_names: [d1, d2, theta3]             # names of d1, d2, theta3, in that order

# "/**/NAME" matches the node in any namespace.
/**/ppr_dynamics:
  ros__parameters:
    max_dt: 0.1                               # longest gap within one stream of states [s], > 0

/**/ppr_sim:
  ros__parameters:
    publish_rate: 500.0                       # joint_states rate, simulated time [Hz]
    time_step: 0.001                          # RK4 step [s], in (0, 0.1]
    initial_position: [0.0, 0.0, 0.0]         # [d1 m, d2 m, theta3 rad]
    initial_velocity: [0.0, 0.0, 0.0]         # [m/s, m/s, rad/s]
    initial_effort: [0.0, 0.0, 0.0]           # held until the first command [N, N, N.m]
    position_lower_limits: [-.inf, -.inf, -.inf]   # hard stops [m, m, rad]; -.inf: none
    position_upper_limits: [.inf, .inf, .inf]      # hard stops [m, m, rad]; .inf: none
