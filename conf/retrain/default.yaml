# The retraining cycle of Sec. 2.3-2.4 (generations 1 -> 2 -> 3): generation k optimises the
# regular training shapes (both stages), the optimised inputs run on the twin, and generation
# k+1 continues training from generation k on all logs so far (ddtp.pipeline.retrain_inputs).
generation: 2                 # the input set made: gen<generation>, with the gen<generation-1> ANN
shapes: [circle_r2mm, circle_r4mm, polygon3_r5mm, polygon4_r5mm, polygon5_r5mm, polygon6_r5mm,
         polygon8_r5mm, spiral2_r4mm]    # training shapes (conf/geometry training:), 12-30 mm
a_max_m_s2: [1.0, 3.0]        # every shape at every a_max (the test cases' Table 2.2 values)
include_stage1: true          # also run stage 1's input alone (the optimiser's other output)
