"""DVC stage `model_accuracy` as a Hydra app: `python stages/model_accuracy.py [key=value ...]` (`-m` to sweep)."""

from ddtp.cli import stage_main
from ddtp.pipeline.model_accuracy import run

if __name__ == "__main__":
    stage_main(run, "model_accuracy", __file__)
