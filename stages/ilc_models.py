"""DVC stage `ilc_models` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.ilc_models import run

if __name__ == "__main__":
    stage_main(run, "ilc_models", __file__)
