# The paper's two experiments (Section 4; docs/paper.md §10) as a mission the station flies itself.
#
#   gcs mission run examples/paper_scenarios.yaml          # GCS_URL, GCS_TOKEN
#
# On the simulator (`gcs run --initial-depth 0.2`). Each scenario starts settled at 0.2 m and 0°
# and flies the reference of `gcs reproduce`: depth 0.2 -> 0.6 -> 0.4 -> 0.7 m, heading
# 0 -> 90 -> -45 -> 30°, minimum-jerk moves over 30 s. Scenario 2 adds 7.7 N of buoyancy and
# raises the yaw damping N_r by 90 % (the paper's floats and plastic sheet).
name: paper scenarios 1 and 2
description: NLPD+ (paper Case 2 gains), nominal then perturbed vehicle
arm: true
finish: disarm
steps:
  - type: preset
    name: paper-case2
  - type: disturbance
    buoyancy_n: 0.0
  - type: goto
    label: to the start, 0.2 m and 0 deg
    depth_m: 0.2
    yaw_deg: 0.0
    duration_s: 3
  - type: wait_settled
    depth_tol_m: 0.005
    yaw_tol_deg: 0.5
    for_s: 3
    timeout_s: 60
  - type: trajectory
    label: scenario 1, nominal
    depth_m: [[0, 0.2], [5, 0.6], [12, 0.6], [17, 0.4], [22, 0.4], [26, 0.7], [30, 0.7]]
    yaw_deg: [[0, 0], [4, 90], [10, 90], [14, -45], [20, -45], [24, 30], [30, 30]]
  - type: disturbance
    label: the floats and the plastic sheet
    buoyancy_n: 7.7
    damping_scale: {yaw: 1.9}
  - type: goto
    label: back to the start
    depth_m: 0.2
    yaw_deg: 0.0
    duration_s: 5
  - type: wait_settled
    depth_tol_m: 0.04
    yaw_tol_deg: 0.5
    for_s: 3
    timeout_s: 60
  - type: trajectory
    label: scenario 2, +7.7 N buoyancy, N_r +90 %
    depth_m: [[0, 0.2], [5, 0.6], [12, 0.6], [17, 0.4], [22, 0.4], [26, 0.7], [30, 0.7]]
    yaw_deg: [[0, 0], [4, 90], [10, 90], [14, -45], [20, -45], [24, 30], [30, 30]]
  - type: disturbance
    label: back to the nominal vehicle
    buoyancy_n: 0.0
