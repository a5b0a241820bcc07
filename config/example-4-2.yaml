# Example 4.2 (Sec. 4.5): regulation of (4.49), Figures 4.2-4.4.
design:
  c: [25.0, 10.0]          # printed
  theta_sign: [1.0, 1.0]   # A4.6: the known signs of θ (true θ = [2, 4])
  Q: [[1.0, 0.0], [0.0, 1.0]]   # not printed: our choice for (4.39)
  P_z: [[10.0, 0.0], [0.0, 10.0]]   # printed P_z = 10 I
  Q_z: null                # null: Q_z = 0 (the sampled margin is reported)
  Gamma: 0.1               # printed Γ = 0.1 I (the known 1s are not estimated)
  sigma: 0.0               # σ-modification (4.46) off, as in the thesis
  # The thesis keeps Z5 = z2 paired with f_z2 ≡ 0 (q = 5); the automatic
  # reduction would drop it (q = 4). Keeping it reproduces the printed layout
  # and initial values; the closed loop is identical either way.
  keep: ["1*z2"]
  sample_low: [-5.0, -5.0]
  sample_high: [5.0, 5.0]
model:
  theta: [2.0, 4.0]        # printed true θ
sim:
  t_final: 20.0
  dt: 0.005
  record_every: 2
  x0: [1.0, 1.0]
  z0: [-1.0, -1.0]         # Z(0) = [-1, -1, -1, -1, -1] printed
  theta_hat0: [0.0, 0.0, 0.0, 1.0, 1.0]
  z_hat0: [0.0, 0.0, 0.0, 0.0, 0.0]
