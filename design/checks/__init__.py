"""Proof checks: Lie brackets and LARC, Lyapunov identities, equilibria, limits, set points.

Every check here is exact (SymPy algebra on symbolic parameters) unless its
docstring says it is numerical.
"""
