# Target geometries (ddtp.geometry): the letters and airfoil test cases and training shapes.
letters:
  chars: urch                 # the letters of the thesis's test case (ETH logo: u, r, c, h)
  font_size_m: 0.01           # DejaVu Sans Bold em size, sized for 0.5-1.5 s per letter (kinematic)
  origin_m: [0.10, 0.12]      # baseline-left of the first letter
  advance_m: 0.009
airfoil:
  chord_m: 0.024              # sized for a kinematic traversal of 1-1.5 s at a_max = 1 m/s^2
  leading_edge_m: [0.12, 0.08]
  max_spacing_m: 2.0e-5
  spar_cut: {x_cut: 0.06, y_lo: -0.01, y_hi: 0.03}   # chord fractions (Fig. 2.2, "L")
training:                     # regular shapes of many sizes (Sec. 2.3)
  circle_radii_m: [0.001, 0.002, 0.004, 0.008, 0.016, 0.03]
  polygon_sides: [3, 4, 5, 6, 8]
  polygon_radii_m: [0.002, 0.005, 0.012, 0.025]
  spiral_turns: [2, 4]
  spiral_radii_m: [0.004, 0.012, 0.03]
  margin_m: 0.035
  seed: 11
kinematics:                   # the sizing check: kinematic time-optimal traversal
  a_max_m_s2: 1.0
  v_max_m_s: 1.5
  ds_m: 2.0e-5
  letters_time_range_s: [0.5, 1.5]
  airfoil_time_range_s: [1.0, 2.0]   # the outline is the .dat points densified linearly: it turns by up to 9 degrees at them
