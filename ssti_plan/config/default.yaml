# ssti-plan default configuration. Every key is documented in docs/config.md.
# Precedence: these package defaults < a user file (--config FILE) < explicit overrides (--set).
vehicle:
  length_m: 4.8
  width_m: 1.9
  wheelbase_m: 2.8
  rear_overhang_m: 1.0
  min_turn_radius_m: 6.0
  max_steer_rate_radps: 0.7
  max_accel_mps2: 2.0
  max_decel_mps2: 3.5
  max_jerk_mps3: 3.0
  max_lat_accel_mps2: 2.5
  max_speed_mps: 20.0
  max_reverse_speed_mps: 2.5
map:
  default_lane_width_m: 3.66
  strict: false
sim:
  control_hz: 50.0
  plan_hz: 10.0
  lidar: true
  lidar_resolution_deg: 0.5
  steer_lag_s: 0.1
  accel_lag_s: 0.25
