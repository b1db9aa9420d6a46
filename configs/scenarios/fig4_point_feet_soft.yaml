# Paper Fig. 4b / 5: IPF with point feet, T = 0.2 s, soft CoP constraints (Table II right column).
nmpc: point_feet
plant: ipf_ideal
duration: 6.0
gait: {step_duration: 0.2, step_length: 0.0, step_width: 0.145}
replan_period: 0.1
