"""DVC stage `ilc_campaign` (one per campaign: ilc.campaign=<name>) as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.ilc_campaign import run

if __name__ == "__main__":
    stage_main(run, "ilc_campaign", __file__)
