"""DVC stage `report` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.report import run

if __name__ == "__main__":
    stage_main(run, "report", __file__)
