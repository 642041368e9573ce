# Example 1 baseline: the linear prescribed-time law of Song et al. (2017) as quoted in the paper,
# tp = 6.2 s, k1 = k2 = 0.6, k = 1, x0 = [-1, 0, 1]. song2017.reading: corrected reads the
# factor printed as v^4 before (k1 w1' + k2 w1'') as v^-4, which gives the closed loop
# s' = -k mu0 s (s = w1'' + k2 w1' + k1 w1); printed keeps v^4, a very stiff law
# (docs/paper.md, item 7).
/**:
  ros__parameters:
    order: 3
    system.a: [0.0, 0.0, 0.0]
    system.c: [1.0, 0.0, 0.0]
    rate_hz: 1000.0
/**/plant:
  ros__parameters:
    x0: [-1.0, 0.0, 1.0]
    substeps: 4
    duration: 10.0
/**/controller:
  ros__parameters:
    law: song2017
    feedback: state
    tp: 6.2
    song2017.k: 1.0
    song2017.gains: [0.6, 0.6]
    song2017.reading: corrected
    # The sampled loop at 1 kHz diverges unless mu0 is frozen about 1 s before tp (its gain
    # k mu0 = k (tp/(tp-t))^4 times the 1 ms period exceeds 2 from t ~ 5 s): the numerical
    # weakness Remark 4 points at. Measured: freeze 0.8 s -> NaN, 1.0 s -> |x(tp-)| = 4e-5.
    guard.freeze_before: 1.0
