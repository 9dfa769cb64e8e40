"""Optimal avoidance: QP (cvxpy + Clarabel) and NLP (CasADi + IPOPT) formulations."""
