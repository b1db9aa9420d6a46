# Table II (finite_feet.yaml) plus step-timing adaptation: the only difference is the timing block at the end.
# NMPC for the IPF / COMAN with finite-sized feet: Table II, left column.
# Units: SI (m, s, kg, rad, N m). Limits from the authors' COMAN implementation
# (../shared/reference/nmpc_parameters.md).
name: finite_feet_timing
model:
  mass: 31.46          # kg, COMAN URDF (paper: 31 kg)
  gravity: 9.81        # m/s^2
  inertia_x: 0.3146    # kg m^2, flywheel I_x = m * 0.1^2
  inertia_y: 0.3146    # kg m^2
  com_height: 0.4668   # m, nominal pendulum height h_c_ref
horizon:
  dt: 0.1              # s, Delta t
  n_samples: 10        # N_h
weights:               # Table II, finite feet
  alpha_cx: 1.0e4
  alpha_cy: 5.0e3
  alpha_cz: 2.0e7
  alpha_theta_r: 8.0e3
  alpha_theta_p: 2.0e4
  beta_cx: 100.0
  beta_cy: 100.0
  beta_cz: 100.0
  beta_theta_r: 100.0
  beta_theta_p: 100.0
  gamma_cx: 10.0
  gamma_cy: 10.0
  gamma_cz: 50.0
  gamma_theta_r: 10.0
  gamma_theta_p: 10.0
  delta_dx: 5.0e7
  delta_dy: 1.0e7
  lambda_xi: 5.0e8
cop:
  x: [-0.03, 0.07]     # m about the ankle (sole spans [-0.07, 0.13])
  y: [-0.05, 0.05]     # m
  soft: true           # eq. 9 with the 4 slacks
  max_slack: 1.0       # m, numerical safeguard
limits:
  step_x: [-0.2, 0.3]          # m, foothold x relative to the previous one
  step_y_first: [0.0426, 0.3452]  # m, first foothold away from the stance foot
  step_y_later: [0.11, 0.3452]    # m, later footholds (inner bound: foot width + 0.01)
  com_height_band: 0.1         # m, |c_z - c_z_ref|
  roll: [-0.0872665, 0.1745329]   # rad, [-5, 10] deg on a left stance, mirrored on a right one
  pitch: [-0.1745329, 0.1745329]  # rad, [-10, 10] deg
  torque_x: [-60.0, 80.0]      # N m, hip roll torque on a left stance, mirrored on a right one
  torque_y: [-80.0, 80.0]      # N m, hip pitch torque
  landing_speed_x: [-2.0, 3.0] # m/s, change of the planned landing point
  landing_speed_y: [-2.0, 2.0] # m/s
  vertical_acc_margin: 1.0     # m/s^2, cdd_z >= -g + margin (positive leg force)
strategies:            # all four balance strategies (ablations: configs/nmpc/ablation_*.yaml)
  hip: true
  stepping: true
  height: true
sqp:
  max_iterations: 3    # N_s
  tolerance: 1.0e-8    # epsilon of eq. 12
  termination: min     # the paper's rule: min over blocks of max |dX|
  backend: daqp        # any installed qpsolvers backend
  scale: true
timing:                # step-timing adaptation (the paper's second future work; docs/nmpc.md)
  adaptive: true
  min_duration: 0.2    # s, shortest step (the point-feet gait's T; 0.3 s: 1.39x instead of 1.59x on IPFPush-v0)
  max_duration: 1.0    # s, longest step (its end stays inside the 1 s horizon)
  candidates: 8        # other remaining durations tried when the plan needs CoP slack (4: 1.39x)
  trigger_slack: 0.001 # m
