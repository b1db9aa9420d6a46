# Paper Sec. IV-B.1: COMAN stepping in place, forward push on the pelvis at 2.4 s for 0.1 s
# (the simulation clock starts with the robot standing; the gait starts at 1.2 s, so the
# push arrives mid-step). The push-recovery table scales this force per config.
nmpc: finite_feet
plant: coman
duration: 6.0
gait: {step_duration: 0.8, step_length: 0.0, step_width: 0.145}
pushes:
  - {time: 2.4, duration: 0.1, force: [150.0, 0.0, 0.0]}
replan_period: 0.05
