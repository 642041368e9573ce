# Example 1 of Ye & Song: third-order chain, NTV prescribed-time state feedback (Theorem 1, r = 1),
# x0 = [-1, 0, 1], a = b = 1, k = 6, tp = 6 s; after tp the r = 0 law with gain 1 (Remark 3).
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
    law: ntv
    feedback: state
    tp: 6.0
    ntv.r: 1
    ntv.k: 6.0
    ntv.k_post: 1.0
    ntv.h_a: 1.0
    ntv.h_b: 1.0
    guard.freeze_before: 0.01
    guard.switch_before: 0.0
