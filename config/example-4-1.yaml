# Example 4.1 (Sec. 4.5): reduction of the modified form (4.14)-(4.15), design only.
# The thesis gives no functions, only m = 2, p = 3 and B_z diagonal; the
# representative smooth functions below (scenarios/adaptive.py) are nonzero
# everywhere unless a case sets an entry to zero. Each case says whether the
# zero entry is declared structurally or detected on sampled states.
system:
  n: 2                 # x = [x1, x2], M = [[0,1],[0,0]], h = [0,1]
  sample_low: [-3.0, -3.0]
  sample_high: [3.0, 3.0]
  n_samples: 128
  seed: 0
cases:
  - name: general
    fz_zero: false
    gz12_zero: false
    declare: sampled
    thesis_q: 8
  - name: "f_z = 0"
    fz_zero: true
    gz12_zero: false
    declare: structural
    thesis_q: 6
  - name: "g_z12 = 0"
    fz_zero: false
    gz12_zero: true
    declare: sampled
    thesis_q: 7
