# A case where the decentralized design matters (issue 3): Example 3.1's structure
# (companion form, B = e_n, C = e_1^T, the same normalised all-ones H_i, the same
# coupling pattern) with lightly damped subsystems
#   A1: s^2 + 2 zeta omega s + omega^2,   A2: (s + real_pole)(s^2 + 2 zeta omega s + omega^2)
# and the sign-definite interconnection factor (1 + cos(.))/2 in [0, 1] instead of
# cos(.) (with cos the coupling averages out at large amplitude and the open loop only
# oscillates). Both satisfy (3.2) with the same alpha_i, H_i. The open loop is unstable
# at the origin for alpha above ~0.035 and diverges at alpha = 0.2; the LMI route
# certifies alpha = 0.2; the ARE route's conditions certify only alpha ~ 0.01.
plant:
  zeta: 0.02
  omega: 1.0               # [rad/s]
  real_pole: 1.0           # [1/s]
  alpha: [0.2, 0.2]
  x0: 5.0
  xhat0: 0.0
lmi:
  bounded: true
  margin: 0.5
  margin_step2: 1.0e-3
  definiteness: 1.0e-6
  alpha_bar: 0.001
  beta_bar: 0.0001
  solvers: [CLARABEL, SCS]
  margin_sweep: [0.1, 0.5, 1.0]   # Step-1 margins tried for the "largest alpha certified" table
certificate:
  margin: 1.0e-6
are:
  # the plain ARE route (Example 3.1's constants) and the best pre-feedback variant
  # (Remark 3.7 by pole placement, Remark 3.13 weights) found by a small grid search
  plain:
    - {eta: 0.000001, eta_tilde: 0.000001, eps: 0.01}
    - {eta: 0.000001, eta_tilde: 0.000001, eps: 0.01}
  prefeedback:
    controller_poles: [[-0.7, -0.8], [-0.7, -0.8, -1.5]]
    observer_poles: [[-4.0, -5.0], [-4.0, -5.0, -6.0]]
    tuning: {eta: 0.001, eta_tilde: 0.001, eps: 1.0, eps1: 10.0, eps2: 1.0, eps3: 0.1}
  alpha_search_max: 2.0
threshold:
  alpha_max: 2.0           # search range for the open-loop linearisation threshold
sim:
  t_final: 40.0
  dt: 0.002
  record_every: 5
  blowup: 1.0e6            # stop a run once ||x|| exceeds this
