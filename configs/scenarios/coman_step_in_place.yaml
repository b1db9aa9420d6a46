# COMAN (MuJoCo, finite feet) stepping in place for 20 s after the 1.2 s weight shift.
nmpc: finite_feet
plant: coman
duration: 21.2
gait: {step_duration: 0.8, step_length: 0.0, step_width: 0.145}
replan_period: 0.05
