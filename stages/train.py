"""DVC stage `train` as a Hydra app: `python stages/train.py [key=value ...]` (`-m` to sweep)."""

from ddtp.cli import stage_main
from ddtp.pipeline.train import run

if __name__ == "__main__":
    stage_main(run, "train", __file__)
