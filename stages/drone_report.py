"""DVC stage `drone_report` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.drone_report import run

if __name__ == "__main__":
    stage_main(run, "drone_report", __file__)
