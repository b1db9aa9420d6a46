# COMAN (finite feet) climbing the 5 cm stairs of scene_stairs.xml: 4 risers, 0.5 m treads,
# the first riser at x = 0.15 m. A 0.2 m foot does not fit on a 0.15 m tread, so the steps
# are 0.25 m long and each stair takes two of them: every swing foot rises 5 cm.
nmpc: finite_feet
plant: coman
scene: stairs
duration: 9.2
gait: {step_duration: 0.8, step_length: 0.25, step_width: 0.145,
       step_heights: [0.0, 0.05, 0.05, 0.10, 0.10, 0.15, 0.15, 0.20, 0.20]}
replan_period: 0.05
# The IPF's legs are telescopic, COMAN's are not: the trailing leg, still on the lower stair
# while the CoM rises, would straighten: bend the knees 3 cm more and lift it sooner.
tracking: {com_height_offset: -0.03, hold_fraction: 0.05, lift: 0.06}
