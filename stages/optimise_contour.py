"""The user-contour command: `python stages/optimise_contour.py contour.path=part.csv [optim.a_max_m_s2=2]`."""

from ddtp.cli import stage_main
from ddtp.pipeline.optimise_contour import run

if __name__ == "__main__":
    stage_main(run, "optimise_contour", __file__)
