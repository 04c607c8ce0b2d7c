"""DVC stage `ablation` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.ablation import run

if __name__ == "__main__":
    stage_main(run, "ablation", __file__)
