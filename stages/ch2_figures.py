"""DVC stage `ch2_figures` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.ch2_figures import run

if __name__ == "__main__":
    stage_main(run, "ch2_figures", __file__)
