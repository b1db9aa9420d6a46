# Paper Fig. 3: IPF with finite feet climbing 5 cm stairs over cycles 2-4, pushed at 2 s
# (180 N forward + 100 N left for 0.1 s), T = 0.8 s, steps 0.15 m x 0.145 m.
nmpc: finite_feet
plant: ipf
duration: 6.0
gait: {step_duration: 0.8, step_length: 0.15, step_width: 0.145, step_heights: [0.0, 0.05, 0.10, 0.15]}
pushes:
  - {time: 2.0, duration: 0.1, force: [180.0, 100.0, 0.0]}
replan_period: 0.05
