# Lagrangian dynamics of the planar PPR arm at one state:
#   effort = M(q) qdd + C(q) qd^2 + G(q)
# Joint order d1 [m], d2 [m], theta3 [rad] (joint_names gives the configured names).

std_msgs/Header header
string[] joint_names

float64[3] position             # q   [m, m, rad]
float64[3] velocity             # qd  [m/s, m/s, rad/s]
float64[3] acceleration         # qdd [m/s^2, m/s^2, rad/s^2]
bool acceleration_estimated     # false when acceleration was not estimated (first state of a stream: qdd = 0)

float64[3] effort               # [F1 N, F2 N, tau3 N.m]
float64[9] mass_matrix          # M(q), row-major [kg, kg, kg.m; ...; kg.m^2]
float64[3] velocity_effort      # C(q) qd^2 [N, N, N.m]
float64[3] gravity_effort       # G(q) [N, N, N.m]

float64 kinetic_energy          # K [J]
float64 potential_energy        # P [J], zero at y = 0
float64 lagrangian              # L = K - P [J]
