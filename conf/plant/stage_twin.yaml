# The stage twin (ddtp.plant.twin.StageTwin): a two-axis linear-motor stage under its built-in
# controller, standing in for the ETEL DXL-LM325 of Sec. 1.2 / Table 1.1.  SI units.
control_rate_hz: 10000        # low-level control loop (Table 1.1: 10 kHz)
input_rate_hz: 400            # the reference trajectory r is given at 400 Hz
log_rate_hz: 400              # logged output rate (a multiple of 400 dividing 10 kHz on request)
encoder_resolution_m: 1.0e-7  # quadrature encoder, 0.1 um
velocity_filter_hz: 800.0     # first-order filter of the differentiated encoder signal (D term)
workspace: {x_min_m: 0.0, x_max_m: 0.3, y_min_m: 0.0, y_max_m: 0.25}
limits:
  a_abs_max_m_s2: 40.0        # refused above (Table 1.1)
  a_recommended_m_s2: 3.0     # warns above
  v_recommended_m_s: 1.5      # warns above
noise:                        # repeatability: band-limited force disturbance
  force_sigma_x_n: 0.11
  force_sigma_y_n: 0.17
  force_bandwidth_hz: 30.0
x:                            # X carriage
  mass_kg: 2.5
  nominal_mass_kg: 2.5
  force_max_n: 25.0           # peak force; F = F_max tanh(u / F_max)
  bandwidth_hz: 9.0
  coulomb_n: 1.5
  stiction_n: 2.0
  stribeck_velocity_m_s: 0.002
  viscous_n_s_m: 4.0
  drag_n_s2_m2: 40.0
  friction_smoothing_velocity_m_s: 1.0e-3
  cogging_amplitude_n: 0.04
  cogging_pitch_m: 0.024
  cogging_phase_rad: 0.0
y:                            # Y carriage: carries the X axis, so heavier
  mass_kg: 7.0
  nominal_mass_kg: 7.0
  force_max_n: 70.0
  bandwidth_hz: 6.5
  coulomb_n: 3.0
  stiction_n: 4.0
  stribeck_velocity_m_s: 0.002
  viscous_n_s_m: 9.0
  drag_n_s2_m2: 80.0
  friction_smoothing_velocity_m_s: 1.0e-3
  cogging_amplitude_n: 0.06
  cogging_pitch_m: 0.024
  cogging_phase_rad: 1.0
# Calibration (measured by the twin_calibration and model_accuracy stages, default profile, with the
# values in this file; see reports/twin_calibration.md and reports/tables/table_2_1.md):
#   letter r at constant speed in 0.783 s: L2 264.2 um (target 150-600; thesis, experimental 305.6)
#   8x slower (6.26 s): L2 29.6 um (target < 40); Y errs more than X (sigma 472.8 vs 247.4 um)
#   repeatability over 8 runs: x 2.15, y 2.10 um (Table 1.1: about 2 um)
#   4-state LTI vs ANN on the same validation data: x 19.4 vs 3.70 um (5.2x), y 32.0 vs 5.04 um (6.4x)
# How the values were found: with Y's peak force at 45 N (6.4 m/s^2 with 7 kg) and cogging 0.08 /
# 0.15 N, 40 epochs left the Y ANN at 12.9 um (X 4.9 um) on validation, its training curve erratic:
# saturation dominated.  At 70 N (10 m/s^2, as X) and cogging 0.04 / 0.06 N it reaches the values
# above.  Cogging at 0.08 / 0.15 N moved the output by 1.1 / 1.6 um rms on validation inputs, error
# that the offset-free (position-blind) ANN cannot learn; the force noise alone gives 2.3 / 2.2 um.
calibration:                  # targets checked by the twin_calibration stage
  letter: letter_r
  duration_s: 0.783           # thesis Sec. 3.6 / Fig. 3.11: letter r in 0.783 s, 305.6 um rms
  slow_factor: 8.0
  rms_range_um: [150.0, 600.0]
  slow_rms_max_um: 40.0
  lti_over_ann_min: 5.0       # LTI sigma / ANN sigma on the same validation data (model_accuracy stage)
  repeat_runs: 8
  settle_s: 0.0
