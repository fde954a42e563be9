# Tune the depth loop with the paper's Case 2 procedure, then fly the identification manoeuvre
# with the tuned gains: the dive it records is the one `gcs identify` (or the Model tab) reads.
#   gcs mission run examples/tune_and_identify.yaml
name: tune and identify
description: guided Case 2 tuning of depth around 0.5 m, then a 90 s heave and yaw identification at 0.6 m
arm: true
finish: hold
steps:
  - {type: preset, name: paper-case2}
  - {type: goto, depth_m: 0.5, yaw_deg: 0.0, label: "to the tuning depth"}
  - {type: wait_settled, depth_tol_m: 0.02, yaw_tol_deg: 2.0, for_s: 2, timeout_s: 60, on_timeout: surface}
  - type: guided_tuning
    label: "tune depth (Case 2)"
    axis: depth
    setpoint: 0.5
    observe_s: 10
    timeout_s: 1200
    on_timeout: hold
  - {type: identify, axes: [heave, yaw], depth_m: 0.6, yaw_deg: 0.0, duration_s: 90, seed: 1,
     label: "identification manoeuvre"}
  - {type: hold, duration_s: 3}
