# Chapter 3: optimisation-based ILC with SQP steps (ddtp.ilc, Algorithm 1).  SI units unless stated.
shape: letter_r               # the target of every campaign (Sec. 3.4: the letter r)
durations_s:                  # T = (N - 1) / rate; the trajectory has N samples at plant.input_rate_hz
  main: 0.7825                # N = 314 (Sec. 3.4: 314 points, 0.785 s; Fig. 3.11: 0.783 s)
  short: 0.5475               # N = 220 (Fig. 3.12: 0.548 s)
cost:                         # (3.12a)
  q_a: 1.0e6                  # on ||p - Xi||^2, m^-2
  r_a: 1.0e-2                 # on ||d2 u||^2
  regularise_per_sample: true # d2 u as a difference per sample^2 (no 1/dt^2; see ddtp.ilc.obilc): with 1/dt^2 the term
                              # outweighs a 10 um error 250x at 400 Hz; letter r, 12 steps: 41.7 vs 11.9 um (QPs 15x faster)
limits:                       # (3.12c-f) on the interior; across the rest transitions at both ends only boundary_a_max
  v_max: 2.0
  a_max: 2.0
  j_max: 500.0
  boundary_a_max: 38.8        # |u(1) - u(0)|, |u(N-1) - u(N-2)| <= this dt^2: the machine's limit (0.97 x 40, Table 1.1)
  rest_padding: 3
step:                         # (3.11): eta_k = eta0 k^-c; stop when rms(dz*) < tolerance_um
  eta0: 1.0
  c: 0.5                      # a campaign with its own `c` list sweeps it; `-m ilc.step.c=...` sweeps any campaign
  tolerance_um: 0.05
osqp: {eps_abs: 1.0e-2, eps_rel: 1.0e-2, max_iter: 20000}   # um and relative: the du of a step to 1 %, far below the 2 um noise (reports/benchmarks.md times the QPs)
processes:                    # the true process a campaign runs its trials on
  nl2:                        # the thesis's simulations: NL2 plus the non-repeating w of (3.1)
    model: models/ann/nl2_gen3
    disturbance_um: 2.0       # w iid Gaussian per sample and axis
    seed: 11
  twin:                       # its experiments: the stage twin (its own repeatability noise)
    seed: 12
gradients:                    # the gradient models F (3.9a) the campaigns name
  lm: {kind: linear, model: "${paths.linear_model}", rtol: 1.0e-3}   # Markov parameters below 0.1 % of the largest dropped (rms unchanged, QP 40 % faster than 1e-6)
  nl1: {kind: ann, model: models/ann/nl1_gen3}
  nl2: {kind: ann, model: models/ann/nl2_gen3}
  nl1_smooth: {kind: ann_smooth, model: models/ann/nl1_gen3, sigma_um: 20.0, samples: 8, seed: 3}   # beyond the thesis
inits:                        # the initial inputs (ilc_inits): stage 1 at the a_max whose T is the duration
  a_max_bracket: [0.05, 3.0]  # bisection range (log scale) for stage 1's time-optimal T
  search_iterations: 10
  stage2: {nl1: models/ann/nl1_gen3, nl2: models/ann/nl2_gen3}
table_3_1:
  logs: [gen1, gen2, gen3]    # validation split of these logs,
  max_acceleration_m_s2: 3.0  # trajectories designed with an acceleration up to this
staircase:                    # Fig. 3.10: NL1's x output for u = {l, 2l, ..., 80 l}
  l0_m: 1.0                   # l in [l0, l0 (1 + relative_range)] m: the thesis's family, an 80 m ramp, far outside
  l0_in_range_m: 1.25e-4      # the training data (features ~1e4 sigma); and the same shape at 0.05 m/s, inside it
  relative_range: 5.0e-6
  points: 600
campaign: sim_models          # the campaign `stages/ilc_campaign.py` runs (dvc.yaml runs each)
campaigns:                    # process: nl2 (simulation) | twin; inits: constant_speed | stage1 | stage2_nl1 | stage2_nl2
  sim_models:   {process: nl2,  duration: main,  inits: [constant_speed], gradients: [lm, nl1, nl1_smooth], iterations: 20, c: []}
  sim_inits:    {process: nl2,  duration: main,  inits: [stage1, stage2_nl1], gradients: [lm, nl1], iterations: 20, c: []}
  sim_stepsize: {process: nl2,  duration: main,  inits: [stage1], gradients: [lm], iterations: 50,
                 c: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]}
  twin_inits:   {process: twin, duration: main,  inits: [constant_speed, stage1, stage2_nl1, stage2_nl2], gradients: [lm],
                 iterations: 12, c: []}
  twin_models:  {process: twin, duration: short, inits: [constant_speed], gradients: [lm, nl1, nl1_smooth], iterations: 12, c: []}
