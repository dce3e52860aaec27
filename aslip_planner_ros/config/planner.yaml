# Defaults of the planner node (aslip_planner). Topics and parameters are SI,
# except the model's and the cases' (stiffness, damping, accel_limit,
# ground_offsets, speed_errors, step_bounds): nondimensional, in leg units
# (l0, m g, sqrt(g l0)) as their comments say. A robot is described in SI in
# the group robot (config/robot_paper.yaml, robot_compact.yaml: give one
# after this file); its zeros leave a value to the names before it.
# While configured only method, time_budget, fallback, prepare_next,
# prepare_ahead, prediction_tolerance, apex_vz_tolerance, plan_from_leg_state,
# multi_step, step_bounds, apex_frames and the trajectories' names can be
# changed (params.LIVE_PARAMETERS); the rest while unconfigured, except diagnostics_rate, warm_up, solver_reserve, autostart, library and library_learn:
# read-only, set at launch.
/**:  # every node that reads this file, whatever its name and namespace
  ros__parameters:
    method: robust              # robust | min_effort
    ground_offsets: [0.10, 0.05, -0.05, -0.10]  # ground-height offsets of the robust cases [l0]
    case_set: height            # height | height+impedance (and soft ground) | all (and start-speed errors)
    cases: [""]                 # robust cases added to the set: "name=value,..." of any disturbance kind's parameters ("" = none)
    ground_stiffness_ratios: [2.0, 10.0]  # soft-ground cases: ground / leg stiffness
    ground_damping_ratio: 1.0   # soft-ground cases: ground / leg damping
    speed_errors: [0.02, -0.02] # start-speed error cases [sqrt(g l0)]
    linking: linear             # linear | cubic
    nodes: [12, 24, 12]         # descending flight, stance, ascending flight
    collocation: hermite_simpson  # stance dynamics: hermite_simpson | trapezoidal
    control_points: 0           # shared control points; 0 = 4 per case of its own touchdown (at least 20)
    case_goal_tolerance: -1.0   # disturbance cases' goal apex [l0, sqrt(g l0)]; 0 = exact; -1 = exact up to 5 cases of their own touchdown, 3e-4 beyond
    touchdown_curvature: 0.0    # largest curvature of the touchdown angle over the ground-height cases' drops [rad/l0^2]; 0 = none, 2.0 measured
    thinned_seed_above: 0       # seed a cold solve of a ground-height chain longer than this from the plan of every other case; 0 = never, 5 measured
    gain_terms: 4               # robust_feedback: Bernstein coefficients of each stance feedback gain (1 = constant)
    twin_goal_tolerance: 0.005  # robust_feedback: goal band of the cases that touch down with an earlier one
    leg_length: 1.0             # l0 [m]
    mass: 1.0                   # [kg]
    gravity: 9.81               # [m/s^2]
    stiffness: 20.0             # [m g / l0]
    damping: 0.89               # [m sqrt(g / l0)]
    accel_limit: 5.0            # |r0''| [g]
    robot:                      # the robot in SI (node/params/robot.py); 0 = the value above
      leg_length: 0.0           # l0, the longest set point [m]; 0 = leg_length
      mass: 0.0                 # [kg]; 0 = mass
      gravity: 0.0              # [m/s^2]; 0 = gravity
      stiffness: 0.0            # leg spring [N/m]; 0 = stiffness
      damping: 0.0              # leg damper [N s/m]; 0 = damping
      setpoint_range: [0.0, 0.0]      # shortest, longest set point [m]; [0, 0] = 0.5 l0, l0
      setpoint_rate_limit: 0.0        # |r0'| [m/s]; 0 = none
      setpoint_accel_limit: 0.0       # |r0''| [m/s^2]; 0 = accel_limit
      apex_height_range: [0.0, 0.0]   # apex heights a request may name [m]; [0, 0] = 0.75-2 l0
      apex_speed_range: [0.0, 0.0]    # apex speeds [m/s]; [0, 0] = 0-3 sqrt(g l0)
    gait_limits:                # SI; 0 = none (before 0.10: max_leg_force [m g] etc., now refused)
      max_leg_force: 0.0        # peak leg force [N]
      min_leg_length: 0.0       # shortest leg in stance [m]
      max_compression: 0.0      # largest spring compression [m]
      apex_leg_length: 0.0      # preferred set point at the goal apex [m] (a cost)
    multi_step: true            # goals beyond step_bounds: plan the first of several steps
    step_bounds: [0.15, 0.6]    # largest one-step change of apex height [l0] and speed [sqrt(g l0)]
    solve_time_limit: 10.0      # [s] per IPOPT solve
    time_budget: 0.0            # [s] per plan call; 0 = the touchdown deadline (none without a leg state); < 0 = no limit
    prepare_next: true          # plan the next step in the background from the apex the plan predicts
    prepare_ahead: 2            # steps kept prepared (each solved from the one before's predicted apex)
    prediction_tolerance: [0.005, 0.001, 1.0e-6]  # request - prediction: height [m], speed [m/s], leg [m, m/s]
    fallback: none              # none | min_effort | library: answered (flagged) when the robust plan is late
    apex_vz_tolerance: 0.05     # [m/s]
    apex_frames: [map, odom, ""]  # frames a request's apexes may name ("" = none given)
    setpoint_joint: leg_setpoint          # joint name of setpoint_trajectory
    touchdown_joint: leg_touchdown_angle  # joint name of touchdown_schedule
    touchdown_angle_convention: foot_ahead  # foot_ahead (+ = foot ahead) | rep103 (+ about y: foot behind)
    diagnostics_rate: 2.0       # [Hz]
    quasi_newton_warm_iter: 25  # L-BFGS iterations tried first on a robust warm start; 0 = exact only
    newton_warm_steps: 8        # Newton steps correcting a stored solution before IPOPT (robust warm start); 0 = IPOPT only
    apex_hold_length: 0.75      # set point every plan holds at its apex [l0] (any solved step then answers its apex after any plan); 0 = where each plan has it
    chord_steps: 16             # chord steps from a prepared step's factorised KKT matrix for a request near its start; 0 = none
    warm_up: true               # configure builds every solver (else the first request does)
    solver_reserve: false       # true: a second solver process kept warm, serving at once should the first die (its warm-up's CPU, a second process's memory)
    autostart: false            # configure and activate at start-up (else: lifecycle transitions)
    plan_from_leg_state: true   # plan from the start apex's leg state when it has one (continuity)
    library: ""                 # gait library (.npz) for warm starts; "" = cold solves; read-only (set at launch)
    library_learn: false        # add every cold-solved plan to the library file (atomic rewrite); read-only
