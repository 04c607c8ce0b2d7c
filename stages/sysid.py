"""DVC stage `sysid` as a Hydra app: `python stages/sysid.py [key=value ...]` (`-m` to sweep)."""

from ddtp.cli import stage_main
from ddtp.pipeline.sysid import run

if __name__ == "__main__":
    stage_main(run, "sysid", __file__)
