"""DVC stage `excitation` as a Hydra app: `python stages/excitation.py [key=value ...]` (`-m` to sweep)."""

from ddtp.cli import stage_main
from ddtp.pipeline.excitation import run

if __name__ == "__main__":
    stage_main(run, "excitation", __file__)
