# Example 3: prescribed-time sliding mode (Theorem 3) under F = 0.03 x1 + 0.01 sin(x2) + 0.02 sin(2t),
# dbar = 0.03 (|x1| + 1), a = b = l1 = 1, k = 3, tp = 2 s; after tp the Remark 6 law.
/**:
  ros__parameters:
    order: 2
    system.a: [0.0, 0.0]
    system.c: [1.0, 0.0]
    rate_hz: 1000.0
/**/plant:
  ros__parameters:
    x0: [1.0, -1.0]
    substeps: 4
    duration: 8.0
    disturbance.type: example3
/**/controller:
  ros__parameters:
    law: smc
    feedback: state
    tp: 2.0
    smc.k: 3.0
    smc.h_a: 1.0
    smc.h_b: 1.0
    smc.dbar: [0.03, 0.03, 0.0]
    smc.l: [1.0]
    guard.freeze_before: 0.01
