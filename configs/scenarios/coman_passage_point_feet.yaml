# Paper Fig. 8: the point-foot COMAN walks under a 0.91 m ceiling (x in [0.4, 1.6] m) with
# h_c_ref lowered by 4 cm, then climbs a 2 cm stair at x = 2.0 m. On the robot's point
# contacts the soft CoP of Table II asks for CoPs a point cannot produce (see README), so the
# hard-CoP variant runs here (DAQP solves it); the gait starts at once (no double-support
# weight shift: two point contacts cannot hold the robot still), T = 0.4 s. On a point contact the
# ankle is passive: the torso's world angle (the flywheel) is closed through the stance hip
# (torso_feedback; without it the torso pitched to -25 deg and the robot fell at 1.9 s).
# STILL FALLS (5.1 s): see the README.
nmpc: point_feet
nmpc_overrides: {cop: {soft: false}}
plant: coman
scene: passage
duration: 14.0
gait: {step_duration: 0.4, step_length: 0.1, step_width: 0.145,
       step_heights: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.02]}
passages: [{start_x: 0.1, end_x: 1.8, ceiling_z: 0.91, com_height_offset: -0.04}]
replan_period: 0.05
tracking: {weight_shift_duration: 0.0, lift: 0.04, torso_feedback: 1.0}
