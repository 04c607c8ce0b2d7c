"""DVC stage `ch2_report` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.ch2_report import run

if __name__ == "__main__":
    stage_main(run, "ch2_report", __file__)
