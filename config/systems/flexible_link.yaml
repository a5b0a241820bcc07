# Example 2.1's flexible-link robot (2.59) as a user system: `lipschitz-ctl design --system` /
# `lipschitz-ctl certify --system` read this without any Python. x = [θ_m, ω_m, θ_l, ω_l].
name: flexible-link-user
A: [[0.0, 1.0, 0.0, 0.0], [-48.6, -1.25, 48.6, 0.0], [0.0, 0.0, 0.0, 1.0], [19.5, 0.0, -19.5, 0.0]]
B: [[0.0], [21.6], [0.0], [0.0]]
C: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]
states: [theta_m, omega_m, theta_l, omega_l]
phi: ["0", "0", "0", "-3.33*sin(theta_l)"]   # differentiated by sympy, bounded by interval evaluation
box: {lower: -10.0, upper: 10.0}             # region of the Jacobian bounds (sin is global anyway)
period: 0.001                                # the flexible-link nodes run at 1 kHz
gain_bound: {observer: 57.2032, controller: 9.1157}   # norms of the thesis's printed L and K
