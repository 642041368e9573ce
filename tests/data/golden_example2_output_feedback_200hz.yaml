# Golden parameter file of tests/data/golden_example2_output_feedback_200hz/ (tools/make_golden_bags.py):
# the nodes of that recording ran with exactly this file.
# Example 2 (Lemma 2 observer + Theorem 2) at 200 Hz for 6 s with guard.freeze_before 0.05 s for observer and controller; output, control and state_estimate, every sample (the observer is stateful).
# Derived from src/pt_bringup/config/example2_output_feedback.yaml: /**: rate_hz = 200.0; plant: duration = 6.0; observer: guard.freeze_before = 0.05; controller: guard.freeze_before = 0.05.
/**:
  ros__parameters:
    order: 2
    system.a:
    - 0.0
    - 0.0
    system.c:
    - 1.0
    - 0.0
    rate_hz: 200.0
plant:
  ros__parameters:
    x0:
    - 4.0
    - -3.0
    substeps: 4
    duration: 6.0
observer:
  ros__parameters:
    T: 4.0
    m0: 3
    r:
    - 1.0
    - 1.0
    xhat0:
    - 0.0
    - 0.0
    after_T: constant_gains
    output_hold: linear
    guard.freeze_before: 0.05
controller:
  ros__parameters:
    law: ntv
    feedback: state_estimate
    tp: 6.0
    ntv.r: 1
    ntv.k: 5.0
    ntv.k_post: 1.0
    ntv.h_a: 1.0
    ntv.h_b: 1.0
    guard.freeze_before: 0.05
