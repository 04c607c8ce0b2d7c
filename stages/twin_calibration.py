"""DVC stage `twin_calibration` as a Hydra app: `python stages/twin_calibration.py [key=value ...]` (`-m` to sweep)."""

from ddtp.cli import stage_main
from ddtp.pipeline.twin_calibration import run

if __name__ == "__main__":
    stage_main(run, "twin_calibration", __file__)
