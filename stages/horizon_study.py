"""DVC stage `horizon_study` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.horizon_study import run

if __name__ == "__main__":
    stage_main(run, "horizon_study", __file__)
