"""DVC stage `ilc_inits` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.ilc_inits import run

if __name__ == "__main__":
    stage_main(run, "ilc_inits", __file__)
