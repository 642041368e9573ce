# Example 1, GUAS variant (Theorem 1, r = 0): a = b = 0.01 (near-linear h), k = 0.5, x0 = [-1, 0, 1].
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
    duration: 30.0
/**/controller:
  ros__parameters:
    law: ntv
    feedback: state
    tp: 6.0
    ntv.r: 0
    ntv.k: 0.5
    ntv.h_a: 0.01
    ntv.h_b: 0.01
