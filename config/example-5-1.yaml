# Example 5.1 (Sec. 5.1.5): estimation of time-varying parameters by local polynomials,
# modified least squares with covariance resetting (5.50)-(5.53) vs modified gradient (5.69).
case: 1                        # parameter set of Table 5.1 (1-5); CLI: --case N
cases:                         # Table 5.1: theta1* = sum A sin(w pi t) over [A, w] pairs
  1: {theta1_sines: [[1.0, 0.1]], theta2: 0.5, noise_variance: 0.0}
  2: {theta1_sines: [[1.0, 1.0]], theta2: 0.5, noise_variance: 0.0}
  3: {theta1_sines: [[1.0, 0.1]], theta2: 0.5, noise_variance: 0.01}
  4: {theta1_sines: [[1.0, 1.0]], theta2: 0.5, noise_variance: 0.01}
  5: {theta1_sines: [[1.0, 1.0], [1.0, 0.2]], theta2: 0.5, noise_variance: 0.01}
plant:
  filter_pole: 300.0           # thesis: u_f' = -300 u_f + 300 u, z_f likewise
  input_variance: 0.01         # thesis: random input, zero mean, variance 0.01
  input_hold: 0.01             # ours: the random input is held for 10 ms (bandwidth below the filters)
sim:
  t_final: 20.0                # ours: one period of sin(pi t / 10)
  dt: 0.001                    # sampling / integration step, s
  seed: 51                     # numpy default_rng seed
  skip: 1.0                    # RMS errors are taken after this time (the issue: "after the first second")
estimator:
  orders: [6, 1]               # thesis: theta1* by a 6th-order, theta2* by a 1st-order polynomial
  window: 0.1                  # thesis: T = 0.1 s
  rho0: 2400.0                 # thesis
  rho1: 0.005                  # thesis
  gamma: 2400.0                # thesis: Gamma = 2400 I
  reset_covariance_at_window: true   # (5.51b): P(t0) = rho0 I at every window start t0
