"""DVC stage `drone_flight` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.drone_flight import run

if __name__ == "__main__":
    stage_main(run, "drone_flight", __file__)
