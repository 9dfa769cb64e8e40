"""Optimal avoidance: QPs (Clarabel, cvxpy) and NLPs (CasADi with fatrop or IPOPT)."""
