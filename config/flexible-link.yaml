# Example 2.1 (Sec. 2.6): flexible-link robot, Lipschitz observer and output feedback.
# Every number is the thesis's; see docs/decisions.md for the choices marked (decision).
model:
  A: [[0.0, 1.0, 0.0, 0.0], [-48.6, -1.25, 48.6, 0.0], [0.0, 0.0, 0.0, 1.0], [19.5, 0.0, -19.5, 0.0]]
  B: [[0.0], [21.6], [0.0], [0.0]]
  C: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]
  phi_gain: 3.33            # Φ(x) = [0, 0, 0, -phi_gain*sin(x3)], γ = phi_gain
observer:
  poles: [-9.3275, -8.9203, -9.6711, -4.7722]
  # Two outputs: pole placement is not unique, so the printed L1 is design data
  # (decision). Set to null to place `poles` with python-control instead.
  L1: [[9.3275, 1.0000], [-48.7804, 22.1136], [-0.0524, 3.1994], [19.4066, -0.9032]]
  T: [1.0, 1.0, 1.0, 10.0]  # T_o = diag(...)
  gamma_prime: 0.333
  eps: 0.1111
  eta: 0.1211
  solution: antistabilizing # the solution of (2.49) the thesis prints
controller:
  poles: [-5.8989, -5.6390, -4.9245, -8.9109]
  K1: null                  # single input: placing the stated poles is unique (decision)
  T: [1.0, 1.0, 1.0, 10.0]
  gamma_prime: 0.333
  eta: 3.7947e-4
  solution: antistabilizing # the solution of (2.57) the thesis prints
lipschitz_check:            # numerical check of the claimed γ' on a box (A2.1, (2.46))
  box: 3.14159
  samples: 400
sim:
  t_final: 10.0
  dt: 0.001                 # output/logging period
  plant_substeps: 2         # RK4 substeps per period
  sampled: false            # false: continuous-time loop (thesis); true: ZOH loop as run by the ROS nodes
  x0: [1.0, 1.0, 1.0, 1.0]
  xhat0: [0.0, 0.0, 0.0, 0.0]
  settle_fraction: 0.01
thesis:                     # printed values, for the comparison table
  delta_o: 0.8389
  delta_c: 0.3552
  P_o: [[18.6546, -0.0234, 0.0396, 0.0012], [-0.0234, 5.9522, -12.5731, 1.9503],
        [0.0396, -12.5731, 30.8320, -8.8656], [0.0012, 1.9503, -8.8656, 9.7302]]
  L_prime: [[0.0268, 0.0003], [0.0003, 1.1392], [0.0001, 0.5405], [0.0000, 0.2641]]
  L: [[9.3334, 1.0001], [-48.7804, 22.3665], [-0.0524, 3.3194], [19.4066, -0.3167]]
  P_c: [[13.4725, 1.4496, -8.8421, 17.387], [1.4496, 0.18736, -0.99393, 1.8462],
        [-8.8421, -0.99393, 6.1806, -11.1047], [17.387, 1.8462, -11.1047, 26.2607]]
  K_prime: [[15.6553, 2.0235, -10.7345, 19.9385]]
  K: [[7.8428, 1.1212, -4.3666, 1.1243]]
  K1: [[7.8092, 1.1168, -4.3436, 1.12]]
