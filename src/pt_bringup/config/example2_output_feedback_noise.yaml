# Example 2 with measurement noise y = x1 + 0.001 sin(3t): double integrator, y = x1, prescribed-time observer (T = 4 s, m0 = 3, r = [1, 1],
# xhat0 = 0) and NTV output feedback (Theorem 2, eq. 51: the law on (xhat1, xhat2)),
# k = 5, a = b = 1, tp = 6 s, x0 = [4, -3].
/**:
  ros__parameters:
    order: 2
    system.a: [0.0, 0.0]
    system.c: [1.0, 0.0]
    rate_hz: 1000.0
/**/plant:
  ros__parameters:
    x0: [4.0, -3.0]
    substeps: 4
    duration: 10.0
    noise.type: sine
    noise.amplitude: 0.001
    noise.frequency: 3.0
/**/observer:
  ros__parameters:
    T: 4.0
    m0: 3
    r: [1.0, 1.0]
    xhat0: [0.0, 0.0]
    after_T: constant_gains
    output_hold: linear
    # 0.05 s: near T the gains (~ 1/(T-t)^2) amplify the output's interpolation error
    # between samples; measured ||x(tp-)||: 0.01 s -> 6.0e-6, 0.02 s -> 3.2e-7, 0.05 s -> 2.6e-7
    guard.freeze_before: 0.05
/**/controller:
  ros__parameters:
    law: ntv
    feedback: state_estimate
    tp: 6.0
    ntv.r: 1
    ntv.k: 5.0
    ntv.k_post: 1.0
    ntv.h_a: 1.0
    ntv.h_b: 1.0
    guard.freeze_before: 0.01
