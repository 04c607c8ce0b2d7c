"""DVC stage `ch2_results` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.ch2_results import run

if __name__ == "__main__":
    stage_main(run, "ch2_results", __file__)
