# Excitation inputs for the identification experiments (ddtp.excitation).  Counts come from
# the profile.
seed: 2
hold_s: 0.25                  # hold at the end of each input so the output settles
random:
  duration_s: [4.0, 12.0]
  v_max_m_s: [0.005, 0.4]     # log-uniform per trajectory (letters/airfoil stay below)
  a_max_m_s2: [0.1, 4.0]      # thesis: training data up to about 5 m/s^2
  j_max_m_s3: [20.0, 5000.0]
  retarget_s: [0.05, 1.5]
  margin_m: 0.01
regular:
  speed_m_s: [0.002, 0.12]    # log-uniform, lowered where corners would exceed a_cap
  a_cap_m_s2: 30.0            # below the machine's 40 m/s^2 absolute limit
  max_duration_s: 15.0        # slow speeds on big shapes are raised to fit this
  laps: 2
