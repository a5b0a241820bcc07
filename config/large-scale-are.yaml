# Example 3.1 (Sec. 3.4.2): decentralized output feedback by the ARE route (Sec. 3.3).
# Two subsystems (3.77)/(3.78), h1 = a1 cos(x22) H1 x, h2 = a2 cos(x11) H2 x.
plant:
  alpha: [0.2, 0.2]        # interconnection bounds a_i of (3.2)
  x0: 5.0                  # every entry of x(0)
  xhat0: 0.0               # every entry of xhat(0)
design:
  # eta_i (3.58), eta_tilde_i (3.59), eps_i (3.56) as printed in Sec. 3.4.2;
  # eps1/eps2/eps3 are Remark 3.13's weights (all 1 = the plain design);
  # amplification = eps'_i/eps_i of Remark 3.12: the simulation uses 100 L1 and 10 L2.
  tunings:
    - {eta: 0.1, eta_tilde: 0.5, eps: 0.5, eps1: 1.0, eps2: 1.0, eps3: 1.0, amplification: 100.0}
    - {eta: 0.01, eta_tilde: 0.2, eps: 0.125, eps1: 1.0, eps2: 1.0, eps3: 1.0, amplification: 10.0}
certificate:
  margin: 1.0e-6           # strictness of the fixed-gain check (3.21)
  enabled: true            # also certify the designed gains by (3.21)
sim:
  t_final: 10.0            # [s]
  dt: 0.001                # [s] control period (u held, RK4 for plant and observers)
  record_every: 10         # keep every k-th sample for the figures
