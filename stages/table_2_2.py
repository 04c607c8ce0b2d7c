"""DVC stage `table_2_2` as a Hydra app."""

from ddtp.cli import stage_main
from ddtp.pipeline.table_2_2 import run

if __name__ == "__main__":
    stage_main(run, "table_2_2", __file__)
