"""DVC stage `geometry` as a Hydra app: `python stages/geometry.py [key=value ...]` (`-m` to sweep)."""

from ddtp.cli import stage_main
from ddtp.pipeline.geometry import run

if __name__ == "__main__":
    stage_main(run, "geometry", __file__)
