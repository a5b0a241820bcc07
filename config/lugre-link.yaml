# Example 4.3 (Sec. 4.5): NSK base link with LuGre friction, tracking of
# s_d = sin(0.4πt), Figures 4.6-4.8 (the thesis's are experiments; ours simulate).
model:
  J: 3.4
  sigma: 340.0
  F_s: 11.0
  F_c: 1.557
  omega_s: 0.14
  # Not printed (hardware): θ1 = σ (steady-state friction = g(v)), θ2 micro-damping
  # below the passivity bound 4θ3F_c/(F_s-F_c) = 0.79, θ3 viscous.
  theta: [340.0, 0.7, 1.2]
reference:
  amplitude: 1.0
  omega: 1.2566370614359172   # 0.4π rad/s
design:
  c: [8500.0, 340.0]           # 3.4 * [2500, 100] printed
  theta_sign: [1.0, 1.0, 1.0]  # A4.6: friction coefficients are positive
  Q: [[50.0, 0.0], [0.0, 50.0]]   # the Q implied by the printed (c, P)
  P_thesis: [[626.25, 0.01], [0.01, 0.2501]]
  P_z: [[0.1]]
  Gamma: [5.0, 5.0, 5.0]
  sigma: 0.0
  sample_low: [-5.0, -5.0]
  sample_high: [5.0, 5.0]
sim:
  t_final: 20.0
  dt: 0.002                 # 2 ms, the NSK control period (Sec. 5.2.3)
  plant_substeps: 2
  zeta0: [0.0, 0.0]
  z0: [0.0]
  theta_hat0: [0.0, 0.0, 0.0]
  z_hat0: [0.0, 0.0]
  transient: 2.0            # metrics "after transient" use t > transient
  record_every: 5
  baseline_without_adaptation: true   # also run with Θ̂ frozen at 0 (Γ ≈ 0) for comparison
noise:
  enabled: true
  t_final: 24.0
  std: [0.001, 0.01]        # white measurement noise on [s, ṡ] (rad, rad/s)
  sigma: 0.1                # σ of the σ-modification (4.46) in the comparison run
  seed: 7
