# Paper Fig. 8: the point-foot COMAN walks under a 0.91 m ceiling (x in [0.4, 1.6] m) with
# h_c_ref lowered by 4 cm, then climbs a 2 cm stair at x = 2.0 m onto a platform (terrain by
# position: the robot's steps are not all 0.1 m). On the robot's point contacts the soft CoP
# of Table II asks for CoPs a point cannot produce (see README), so the hard-CoP variant runs
# here (DAQP solves it), T = 0.3 s (0.4 s falls). The lateral DCM-offset bounds are shrunk by
# 2 cm (limits.dcm_margin_y): without it the plans put the final DCM on the inner edge of the
# viable set every other step and the walk drifted up to 1.5 m sideways. Two point contacts
# cannot stand still: the gait starts at once, with the CoM velocity that puts the DCM on the
# gait's initial offset (start_moving, the whole-body QP's default). Position servos fight the
# unactuated pendulum on a point: the torque-level whole-body QP (the default tracker) is needed,
# here one solve per 4 ms (wbc.period; the default 10 ms drifts 1.2 m sideways over the 14 s, 6 ms falls),
# on the model's 2 ms physics step (physics_timestep; at the QP's default 5 ms, with a solve every step, it
# drifts 1.2 m sideways) and with the swing foot settling over its target for 20 % of the swing (the
# settings this file was tuned with; the QP's default is 10 %). ComanPush-v0 with feet="point" takes
# its NMPC overrides and tracking options from this file.
nmpc: point_feet
nmpc_overrides: {cop: {soft: false}, limits: {dcm_margin_y: 0.02}}
plant: coman
scene: passage
duration: 14.0
gait: {step_duration: 0.3, step_length: 0.1, step_width: 0.145, terrain: [[2.0, 0.02]]}
passages: [{start_x: 0.1, end_x: 1.8, ceiling_z: 0.91, com_height_offset: -0.04}]
replan_period: 0.05
# With landing: contact (ComanPush-v1) the 0.3 s swings need a re-planned move's acceleration bound at
# 80 m/s^2 (the default 30 falls at 1.5 s); landing: clock does not read it.
tracking: {lift: 0.04, swing_land_fraction: 0.9, settle_fraction: 0.2, physics_timestep: 0.002, wbc: {period: 0.004},
           swing_max_acceleration: 80.0}
