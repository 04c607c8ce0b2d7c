"""ddtp: data-driven trajectory planning for precision motion systems and autonomous inspection.

Reference implementation of the methods of the thesis in ``shared/reference/thesis.txt``:

- :mod:`ddtp.geometry`    target contours Xi(s), exact deviation and the norms (2.11)
- :mod:`ddtp.plant`       the stage twin: a simulated two-axis stage under its own controller
- :mod:`ddtp.excitation`  input trajectories for the identification experiments (Sec. 2.3)
- :mod:`ddtp.experiments` running inputs on the twin and the logged Parquet datasets
- :mod:`ddtp.sysid`       the 4-state LTI model (2.3) by N4SID
- :mod:`ddtp.model`       the per-axis causal ANN (2.4), Fig. 2.4
- :mod:`ddtp.evaluation`  prediction accuracy (Table 2.1)
"""

__version__ = "0.1.0"
