# Parameters of the PPR arm's nodes: ppr_dynamics (executable ppr_dynamics_node) and the simulator
# ppr_sim (executable ppr_sim_node). SI units: kg, m, s, rad. Start with:
#   ppr_dynamics_node --ros-args --params-file config/ppr_dynamics.yaml
#   ppr_sim_node --ros-args --params-file config/ppr_dynamics.yaml
# Write floats as floats (1.0, not 1): the parameters are declared as doubles and an integer value
# is refused.
# Generated from the declarations: python -m kinodyn.tools.parameter_docs --write

# One "/**" section for both nodes (each takes the parameters it declares): a node-specific section
# ("/**/ppr_sim") would win over command-line -p values, which rcl treats as "/**" too.
/**:
  ros__parameters:

    # The arm itself (one source of truth for both nodes), its description and the diagnostics.
    # Point mass mA at A, carried by joint d1 only [kg]. Valid: >= 0, finite.
    mass_a: 2.0
    # Point mass mB at B, carried by joints d1 and d2 [kg]. Valid: > 0, finite (mB = 0 makes the
    # mass matrix singular at sin(theta3) = 0).
    mass_b: 1.5
    # Point mass mC at C, the end of link 3 [kg]. Valid: > 0, finite (mC = 0 leaves theta3 without
    # inertia).
    mass_c: 0.5
    # Length of link 3, from B to C [m]. Valid: > 0, finite (a3 = 0 leaves theta3 without inertia).
    a3: 0.4
    # Gravitational acceleration g, acting along -Y0 [m/s^2]. Valid: finite.
    gravity: 9.81
    # Names of the joints d1, d2 (prismatic) and theta3 (revolute), in that order, as they appear
    # in joint states and effort messages. Valid: 3 distinct non-empty names.
    joint_names: [d1, d2, theta3]
    # The URDF of the arm, as robot_state_publisher and MoveIt take it. When not empty, the arm
    # comes from it and mass_a, mass_b, mass_c, a3, joint_names show the values read from it (a
    # change of them is then refused); empty: the arm comes from those parameters. Valid: empty, or
    # a URDF of this arm (joints recognised by their place, type and axis).
    robot_description: ''
    # Period of the node's status on /diagnostics (diagnostic_msgs/DiagnosticArray) [s]; 0 switches
    # it off. Valid: >= 0, finite. Read-only (start-up only).
    diagnostics_period: 1.0

    # ppr_dynamics only.
    # Longest gap between the stamps of two joint states that still counts as one stream [s]; after
    # a longer gap (or a stamp that does not increase) the next state starts a new stream and has
    # no acceleration estimate. Valid: > 0, finite.
    max_dt: 0.1

    # ppr_sim only.
    # Publish the simulation time on /clock (rosgraph_msgs/Clock), as simulators do: nodes started
    # with use_sim_time:=true then run on it. Read-only (start-up only).
    publish_clock: true
    # Rate of joint_states, in simulated time [Hz]. Valid: > 0, finite, at most 1 / time_step.
    # Read-only (start-up only).
    publish_rate: 500.0
    # Fixed integration step of RK4 [s]. Valid: (0, 0.1]. Read-only (start-up only).
    time_step: 0.001
    # Initial [d1 m, d2 m, theta3 rad]; applied at start-up. Valid: 3 finite values. Read-only
    # (start-up only).
    initial_position: [0.0, 0.0, 0.0]
    # Initial [d1 m/s, d2 m/s, theta3 rad/s]; applied at start-up. Valid: 3 finite values.
    # Read-only (start-up only).
    initial_velocity: [0.0, 0.0, 0.0]
    # Effort [F1 N, F2 N, tau3 N.m] held from start-up until the first command (e.g. the gravity
    # effort G(q0) to start at rest). Valid: 3 finite values. Read-only (start-up only).
    initial_effort: [0.0, 0.0, 0.0]
    # Hard stops [d1 m, d2 m, theta3 rad]: a joint reaching one stops there, its velocity into the
    # limit zeroed. -.inf: no limit. Valid: not NaN, <= upper.
    position_lower_limits: [-.inf, -.inf, -.inf]
    # Upper hard stops, as position_lower_limits. .inf: no limit. Valid: not NaN, >= lower.
    position_upper_limits: [.inf, .inf, .inf]
    # Largest |effort| per joint [F1 N, F2 N, tau3 N.m]: a command beyond it is saturated (counted,
    # and logged once per episode of saturated commands). Valid: 3 finite values > 0.
    effort_limits: [10000.0, 10000.0, 1000.0]
    # Largest |velocity| per joint [d1 m/s, d2 m/s, theta3 rad/s]: the simulated velocity stops
    # there, as at a hard stop. Valid: 3 finite values > 0.
    velocity_limits: [100.0, 100.0, 100.0]
