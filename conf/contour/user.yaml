# A user's own part (ddtp.geometry.user_contour), optimised by `python stages/optimise_contour.py
# contour.path=part.csv` with the optim group's settings.  The outputs go to output_dir/<name>/.
path: null                    # a CSV (x, y with units in the header) or an SVG path
units: null                   # m | mm | um when the file does not say
closed: null                  # declare closed/open; null: from the file
centre_m: null                # where the part's bounding-box centre goes; null: the workspace centre
margin_m: 0.005               # clearance kept from the workspace edges
linear_model: models/linear/lti.json
ann: ${paths.ann_nl2}        # checkpoint folder (x.pt, y.pt), generation 3 of the retraining cycle; null: stage 1 only
run_on_twin: true             # also trace the result and the constant-speed baseline on the twin
seed: 0
output_dir: outputs/user
