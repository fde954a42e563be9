# A depth survey: down a staircase of 0.2 m steps to 1.0 m, holding each level, then back up.
#
#   gcs mission run examples/depth_staircase.yaml          # GCS_URL, GCS_TOKEN
#
# Each level is reached by a 4 s minimum-jerk move, must settle within 2 cm for 2 s (or the
# mission holds where it is and ends: a timeout), and is held for 10 s. The heading is held at
# its value when the mission starts.
name: depth staircase survey
arm: true
finish: disarm
steps:
  - {type: preset, name: paper-case2}
  - {type: goto, depth_m: 0.2, duration_s: 4}
  - {type: wait_settled, depth_tol_m: 0.02, yaw_tol_deg: null, for_s: 2, timeout_s: 30, on_timeout: hold}
  - {type: hold, duration_s: 10, label: survey at 0.2 m}
  - {type: goto, depth_m: 0.4, duration_s: 4}
  - {type: wait_settled, depth_tol_m: 0.02, yaw_tol_deg: null, for_s: 2, timeout_s: 30, on_timeout: hold}
  - {type: hold, duration_s: 10, label: survey at 0.4 m}
  - {type: goto, depth_m: 0.6, duration_s: 4}
  - {type: wait_settled, depth_tol_m: 0.02, yaw_tol_deg: null, for_s: 2, timeout_s: 30, on_timeout: hold}
  - {type: hold, duration_s: 10, label: survey at 0.6 m}
  - {type: goto, depth_m: 0.8, duration_s: 4}
  - {type: wait_settled, depth_tol_m: 0.02, yaw_tol_deg: null, for_s: 2, timeout_s: 30, on_timeout: hold}
  - {type: hold, duration_s: 10, label: survey at 0.8 m}
  - {type: goto, depth_m: 1.0, duration_s: 4}
  - {type: wait_settled, depth_tol_m: 0.02, yaw_tol_deg: null, for_s: 2, timeout_s: 30, on_timeout: hold}
  - {type: hold, duration_s: 10, label: survey at 1.0 m}
  - {type: goto, depth_m: 0.05, duration_s: 8, label: back up}
  - {type: wait_settled, depth_tol_m: 0.02, yaw_tol_deg: null, for_s: 1, timeout_s: 30, on_timeout: surface}
