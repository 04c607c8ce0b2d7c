"""DVC stage `experiments` as a Hydra app: `python stages/experiments.py [key=value ...]` (`-m` to sweep)."""

from ddtp.cli import stage_main
from ddtp.pipeline.experiments import run

if __name__ == "__main__":
    stage_main(run, "experiments", __file__)
