"""DVC stage `drone_terrain` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.drone_terrain import run

if __name__ == "__main__":
    stage_main(run, "drone_terrain", __file__)
