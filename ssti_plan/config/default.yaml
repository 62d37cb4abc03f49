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
routing:
  turn_penalty_m: 10.0
  straight_tolerance_deg: 30.0
  lane_change_penalty_m: 5.0
  u_turn_penalty_m: 50.0
  zone_factor: 1.2
  objective: distance
  default_speed_mps: 4.4704
  engine: scipy
lane_change:
  horizon_steps: 50
  dt_s: 0.2
  solver: ipopt
  max_iterations: 200
  corridor_margin_m: 0.1
  obstacle_margin_m: 0.2
  w_lateral: 1.0
  w_heading: 1.0
  w_speed: 0.5
  w_accel: 0.1
  w_steer: 1.0
  w_steer_rate: 10.0
  w_jerk: 0.1
  w_lat_jerk: 0.05
  comfort_lat_accel_mps2: 1.0
  comfort_lat_jerk_mps3: 1.0
  min_duration_s: 3.0
  cim_horizon_steps: 60
  cim_dt_s: 0.15
  cim_max_iterations: 150
  receding: true
  receding_horizon_steps: 50
  receding_dt_s: 0.1
  codegen: false
turnaround:
  intervals_per_phase: 14
  u_turn_intervals: 30
  max_phases: 9
  edge_margin_m: 0.05
  max_speed_mps: 3.0
  max_iterations: 300
  probe_iterations: 40
  w_time: 1.0
  w_steer_rate: 1.0
  w_jerk: 0.1
  cim_edge_margin_m: 0.25
acc:
  horizon_steps: 30
  dt_s: 0.1
  standstill_gap_m: 5.0
  time_gap_s: 1.8
  accel_min_mps2: -3.5
  accel_max_mps2: 2.0
  jerk_max_mps3: 2.5
  safe_standstill_gap_m: 2.0
  safe_time_gap_s: 0.6
  far_gap_m: 200.0
  emergency_decel_mps2: 8.0
  emergency_ttc_s: 1.0
  fallback_decel_mps2: 3.0
  w_gap: 0.2
  w_rel_speed: 1.0
  w_speed: 1.0
  w_accel: 1.0
  w_jerk: 0.5
  max_iter: 1000
profile:
  max_accel_mps2: 1.5
  max_decel_mps2: 2.5
  max_jerk_mps3: 1.5
  max_lat_accel_mps2: 2.0
  stop_tolerance_m: 0.1
steering:
  min_length_m: 3.0
  preview_time_s: 0.8
  heading_weight: 0.0
  search_window_m: 10.0
speed_control:
  kp_per_s: 1.0
  ki_per_s2: 0.3
  accel_min_mps2: -4.0
  accel_max_mps2: 2.0
  integrator_limit_mps2: 2.0
  anti_windup: true
cim:
  view_range_m: 60.0
  static_speed_mps: 0.5
  faster_margin_mps: 0.3
  obstacle_margin_m: 2.0
  return_gap_m: 6.0
  merge_gap_m: 4.0
  back_clear_m: 8.0
  exit_margin_m: 5.0
  static_return_gap_m: 1.0
  slow_exit_margin_m: 2.0
  slow_return_min_mps: 1.0
  abort_speed_margin_mps: 1.0
  stopped_mps: 0.1
  backup_distance_m: 6.0
  backup_clear_m: 2.0
  max_space_behind_m: 15.0
  approach_clear_s: 30.0
  turn_area_behind_m: 12.0
  turn_area_ahead_m: 25.0
  turn_margin_m: 1.0
  pass_horizon_step_s: 0.25
  stopped_lead_timeout_s: 8.0
  max_cut_in_decel_mps2: 2.0
lidar:
  range_max_m: 200.0
  range_min_m: 0.5
  range_noise_std_m: 0.02
  rate_hz: 12.5
  fov_deg: 360.0
  mount_x_m: 1.5
collision:
  safety_margin_m: 0.3
  monitor: true
  monitor_horizon_s: 3.0
  monitor_trigger_decel_mps2: 5.0
  monitor_brake_mps2: 8.0
  monitor_hold_s: 0.5
service:
  host: 127.0.0.1
  port: 8080
  workers: 1
  max_body_bytes: 4000000
  solver_time_limit_s: 10.0
  max_maps: 32
  max_sessions: 256
  max_simulations: 16
  simulation_threads: 1
