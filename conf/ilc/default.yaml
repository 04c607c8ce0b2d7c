# Chapter 3: optimisation-based ILC with SQP steps (ddtp.ilc, Algorithm 1).  SI units unless stated.
# The values this group takes from the plant and paths groups (the input rate, the workspace, the
# models' folders) are in links.yaml, merged in here.
defaults:
  - links
  - _self_
shape: letter_r               # the target of every campaign (Sec. 3.4: the letter r)
durations_s:                  # T = (N - 1) / rate; the trajectory has N samples at plant.input_rate_hz
  main: 0.7825                # N = 314 (Sec. 3.4: 314 points, 0.785 s; Fig. 3.11: 0.783 s)
  short: 0.5475               # N = 220 (Fig. 3.12: 0.548 s)
settings: {}                  # (3.10)-(3.12): ddtp.ilc.settings.ILCSettings, its defaults (weights, limits, eta0 and c of
                              # (3.11), OSQP) unless set here; `-m ilc.settings.c=...` sweeps the step size of any campaign
processes:                    # the true process a campaign runs its trials on
  nl2:                        # the thesis's simulations: NL2 (links.yaml) plus the non-repeating w of (3.1)
    disturbance_um: 2.0       # w iid Gaussian per sample and axis
    seed: 11
  twin:                       # its experiments: the stage twin (its own repeatability noise)
    seed: 12
seeds: [0, 1, 2, 3, 4]        # every run once per noise stream s, the child s of its process's seed, shared by the
                              # runs of a campaign (paired comparisons: ddtp.ilc.seeds); tables give mean ± sd
gradients:                    # the gradient models F (3.9a) the campaigns name: ddtp.ilc.gradients, built by
                              # hydra.utils.instantiate at the machine's input rate (their model paths: links.yaml)
  lm: {_target_: ddtp.ilc.gradients.LiftedLinearGradient.load, rtol: 1.0e-3, name: LM}   # Markov parameters below 0.1 % of the largest dropped (sparser QPs)
  nl1: {_target_: ddtp.ilc.gradients.ANNGradient.load, name: NL1}
  nl2: {_target_: ddtp.ilc.gradients.ANNGradient.load, name: NL2}
  nl1_smooth: {_target_: ddtp.ilc.gradients.SmoothedANNGradient.load, sigma_m: 2.0e-5, samples: 8,
               seed: 3, name: NL1-smooth}   # beyond the thesis
inits:                        # the initial inputs (ilc_inits): stage 1 at the a_max whose T is the duration
  a_max_bracket: [0.05, 3.0]  # bisection range (log scale) for stage 1's time-optimal T
  search_iterations: 10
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
