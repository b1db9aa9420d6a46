# Paper Fig. 4a: IPF with point feet, T = 0.2 s, hard CoP constraints (no slack).
# With p_min = p_max = 0 each hard CoP bound pair is two opposite inequalities: a
# degenerate active set. The paper solved it with MATLAB's quadprog (and QuadProg++, a
# Goldfarb-Idnani dual active-set method, elsewhere); the Goldfarb-Idnani backend here
# (quadprog, unscaled as in the paper) reports those QPs infeasible, as in Fig. 4a.
# DAQP, PIQP and Clarabel solve the same QPs: run with
#   nmpc_overrides: {cop: {soft: false}, sqp: {backend: daqp, scale: true}}
# to see the hard-CoP point-foot robot walk (README, "Which claims hold").
nmpc: point_feet
nmpc_overrides: {cop: {soft: false}, sqp: {backend: quadprog, scale: false}}
plant: ipf_ideal
duration: 6.0
gait: {step_duration: 0.2, step_length: 0.0, step_width: 0.145}
replan_period: 0.1
