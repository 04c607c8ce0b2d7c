"""DVC stage `ilc_figures` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.ilc_figures import run

if __name__ == "__main__":
    stage_main(run, "ilc_figures", __file__)
