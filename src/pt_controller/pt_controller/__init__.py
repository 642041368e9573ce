"""Prescribed-time controller node: NTV state/output feedback (Theorems 1-2), sliding mode
(Theorem 3) and baselines, with the phase switch at tp.
"""
