# Example 3.1 (Sec. 3.4.1): decentralized output feedback by the two-step LMI route (Sec. 3.2).
plant:
  alpha: [0.2, 0.2]
  x0: 5.0
  xhat0: 0.0
lmi:
  bounded: true            # Step 1'/2' (3.40)/(3.41) with the gain bounds (3.36)-(3.39)
  margin: 0.5              # F_opt <= -margin I (Step 1); the optimum of the unmargined LMI is on the boundary
  margin_step2: 1.0e-3     # Step-2 matrix <= -margin_step2 I
  definiteness: 1.0e-6     # Y, P_o >= definiteness I
  alpha_bar: 0.001         # (3.36): gamma_i < 1/alpha_bar^2   (printed: 0.001)
  beta_bar: 0.0001         # (3.37): beta_i > beta_bar          (printed "beta_i = 0.0001")
  solvers: [CLARABEL, SCS]
certificate:
  margin: 1.0e-6
  enabled: true
sim:
  t_final: 10.0
  dt: 0.001
  record_every: 10
