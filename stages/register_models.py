"""DVC stage `register_models` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.register_models import run

if __name__ == "__main__":
    stage_main(run, "register_models", __file__)
