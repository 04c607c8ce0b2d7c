"""DVC stage `bench_stage2` as a Hydra app: our stage-2 solver against IPOPT on one instance."""

from ddtp.cli import stage_main
from ddtp.pipeline.bench_stage2 import run

if __name__ == "__main__":
    stage_main(run, "bench_stage2", __file__)
