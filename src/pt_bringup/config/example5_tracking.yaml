# Example 5: a second-order chain with a spring term (x2' = -x1 + u) follows the
# sinusoid r = sin(2 pi 0.1 t) from x0 = [0.5, 0]: the error e = x - (r, r') reaches 0 at tp = 4 s
# (NTV law on e, feedforward r'' and -a.x), then the r = 0 law keeps it there.
/**:
  ros__parameters:
    order: 2
    system.a: [-1.0, 0.0]
    system.c: [1.0, 0.0]
    rate_hz: 1000.0
/**/plant:
  ros__parameters:
    x0: [0.5, 0.0]
    substeps: 4
    duration: 20.0
/**/controller:
  ros__parameters:
    law: ntv
    feedback: state
    tp: 4.0
    ntv.r: 1
    ntv.k: 4.0
    ntv.k_post: 1.0
    ntv.h_a: 1.0
    ntv.h_b: 1.0
    guard.freeze_before: 0.01
    guard.switch_before: 0.0
    reference.sine.amplitude: 1.0
    reference.sine.frequency: 0.1
