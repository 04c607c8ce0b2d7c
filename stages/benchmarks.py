"""DVC stage `benchmarks` as a Hydra app: `python stages/benchmarks.py [key=value ...]` (`-m` to sweep)."""

from ddtp.cli import stage_main
from ddtp.pipeline.benchmarks import run

if __name__ == "__main__":
    stage_main(run, "benchmarks", __file__)
