# Parameters of the simulator of any arm (executable urdf_sim_node, node name urdf_sim). SI units.
# robot_description (required) and joint_names (default: the model's order) are given on the
# command line or by a launch file, e.g.:
#   urdf_sim_node --ros-args --params-file config/urdf_sim.yaml -p robot_description:="$(cat
#   arm.urdf)"
# A description whose comments hold ": " (as xacro writes them) goes in a second --params-file
# instead (docs/urdf_ik.md, "Starting it").
# Generated from the declarations: python -m kinodyn.tools.parameter_docs --write

# "/**" matches the node in any namespace; a node-specific section ("/**/urdf_sim") would win over
# command-line -p values, which rcl treats as "/**" too, so there is none.
/**:
  ros__parameters:
    # Gravitational acceleration in the root link's frame [m/s^2] (REP 103: z up). Valid: 3 finite
    # values.
    gravity: [0.0, 0.0, -9.81]
    # Apply the joints' viscous damping, -d q̇ with d from <dynamics damping> (a mimic joint adds
    # multiplier^2 d to its primary). <dynamics friction> is not simulated.
    damping: true
    # Publish the simulation time on /clock (rosgraph_msgs/Clock), as simulators do: nodes started
    # with use_sim_time:=true then run on it. Read-only (start-up only).
    publish_clock: true
    # Rate of joint_states, in simulated time [Hz]. Valid: > 0, finite, at most 1 / time_step.
    # Read-only (start-up only).
    publish_rate: 500.0
    # Fixed integration step of RK4 [s]. Valid: (0, 0.1]. Read-only (start-up only).
    time_step: 0.001
    # Initial positions [m or rad] in joint_names order; empty: all zero. Applied at start-up.
    # Valid: empty, or one finite value per joint. Read-only (start-up only).
    initial_position: []
    # Initial velocities [m/s or rad/s] in joint_names order; empty: all zero. Applied at start-up.
    # Valid: empty, or one finite value per joint. Read-only (start-up only).
    initial_velocity: []
    # Initial efforts [N or N.m], held until the first command (e.g. the gravity effort G(q0) to
    # start at rest) in joint_names order; empty: all zero. Applied at start-up. Valid: empty, or
    # one finite value per joint. Read-only (start-up only).
    initial_effort: []
    # Period of the node's status on /diagnostics (diagnostic_msgs/DiagnosticArray) [s]; 0 switches
    # it off. Valid: >= 0, finite. Read-only (start-up only).
    diagnostics_period: 1.0
