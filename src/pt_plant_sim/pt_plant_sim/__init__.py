"""Plant simulator node: a canonical-form plant (eq. 1) integrated between samples,
publishing state, output and /clock.
"""
