"""DVC stage `drone_localisation` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.drone_localisation import run

if __name__ == "__main__":
    stage_main(run, "drone_localisation", __file__)
