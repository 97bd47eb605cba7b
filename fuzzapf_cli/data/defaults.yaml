# Default values of a scenario that are not geometry: the paper's gains where the paper
# gives them (section 4.2: xi = 100, K_v = 60), the project's choices elsewhere. How each
# was chosen is written in docs/model.md ("Default gains").
units:
  meters_per_unit: 0.1        # the paper's grid: 1 unit = 10 cm
sim:
  dt: 1.0                     # s
  max_steps: 2000
  seed: 0
planner:
  kind: fuzzy
  xi: 100.0                   # attraction gain (paper)
  eta: 50.0                   # fixed repulsion gain (traditional, improved); middle of (1, 100)
  n: 2.0                      # goal-distance exponent of the improved repulsion
  k_v: 60.0                   # velocity gain in attraction (paper)
  k_v_rep: 20.0               # fixed velocity gain in repulsion (improved)
  velocity_repulsion: closing # reading of eq (10): closing | literal
  length_unit: 0.25           # metres per force-law length unit (docs/model.md, "Scale")
  goal_factor: saturated      # eq (5) goal factor: saturated min(rho_g/rho0, 1)^n | raw rho_g^n
  theta_reference: goal       # fuzzy inputs theta, dv measured from: goal | heading
