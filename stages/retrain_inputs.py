"""DVC stage `retrain_inputs` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.retrain_inputs import run

if __name__ == "__main__":
    stage_main(run, "retrain_inputs", __file__)
