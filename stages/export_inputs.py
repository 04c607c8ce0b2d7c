"""The export command (not a DVC stage): `python stages/export_inputs.py experiments.set=gen1` writes the set as CSV for your machine."""

from ddtp.cli import stage_main
from ddtp.pipeline.export_inputs import run

if __name__ == "__main__":
    stage_main(run, "export_inputs", __file__)
