"""LMI syntheses and certificates for Lipschitz systems beyond Chapter 2 (cvxpy + Clarabel)."""
