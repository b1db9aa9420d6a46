# Paper Fig. 4a: IPF with point feet, T = 0.2 s, hard CoP constraints (no slack).
nmpc: point_feet
nmpc_overrides: {cop: {soft: false}}
plant: ipf_ideal
duration: 6.0
gait: {step_duration: 0.2, step_length: 0.0, step_width: 0.145}
replan_period: 0.1
