# Inverse dynamics of an arm of n joints at one state:
#   effort = M(q) qdd + C(q, qd) qd + G(q)
# Every array is in joint_names order (n names); units by joint type: prismatic m, m/s, m/s^2,
# N; revolute rad, rad/s, rad/s^2, N.m. ppr_dynamics: n = 3, joints d1, d2, theta3.

std_msgs/Header header
string[] joint_names

float64[] position              # q, n values
float64[] velocity              # qd, n values
float64[] acceleration          # qdd, n values
bool acceleration_estimated     # false when acceleration was not estimated (first state of a stream: qdd = 0)

float64[] effort                # tau, n values (PPR: [F1 N, F2 N, tau3 N.m])
float64[] mass_matrix           # M(q), n*n values, row-major: entry (i, j) at i*n + j
float64[] velocity_effort       # C(q, qd) qd, n values (Pinocchio: nle - G; PPR: C(q) qd^2)
float64[] gravity_effort        # G(q), n values: the effort that holds the arm still

float64 kinetic_energy          # K [J]
float64 potential_energy        # P [J], -sum(m g . c) with c the centres of mass in the root link's frame: zero at its origin (PPR: at y = 0)
float64 lagrangian              # L = K - P [J]
