"""DVC stage `ch2_tradeoff` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.ch2_tradeoff import run

if __name__ == "__main__":
    stage_main(run, "ch2_tradeoff", __file__)
