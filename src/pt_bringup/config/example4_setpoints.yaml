# Example 4: Example 1's plant and law moved through three setpoints of x1:
# 1.0 from t = 0, -0.5 from t = 8, 0.25 from t = 16; each segment reaches its setpoint
# at its start + tp (tp = 6 s counted from the segment start), then the r = 0 law holds it.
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
    duration: 24.0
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
    reference.times: [0.0, 8.0, 16.0]
    reference.values: [1.0, -0.5, 0.25]
