"""DVC stage `drone_calibration` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.drone_calibration import run

if __name__ == "__main__":
    stage_main(run, "drone_calibration", __file__)
