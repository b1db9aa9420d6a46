# COMAN (MuJoCo, finite feet) walking forward with 0.15 m steps for 20 s.
nmpc: finite_feet
plant: coman
duration: 21.2
gait: {step_duration: 0.8, step_length: 0.15, step_width: 0.145}
replan_period: 0.05
