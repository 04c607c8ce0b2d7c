"""Stage ``register_models``: every network folder under ``models/ann`` logged with MLflow's PyTorch
flavour and registered (``nl2``, ``nl1``: one version per generation, alias ``gen<g>``), and the
linear model logged as an artifact with its poles (:mod:`ddtp.registry`), so that the models load
from MLflow without a rerun.  ``reports/metrics/register_models.json`` lists what was registered."""

from __future__ import annotations

from typing import Any

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.io import write_json
from ddtp.names import checkpoint_name
from ddtp.registry import checkpoint_folders, linear_poles, pole_metrics, stage_model
from ddtp.sysid import LTIModel
from ddtp.tracking import stage_run


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    folders = list(checkpoint_folders(ctx.inp(cfg.paths.ann_dir)))
    if not folders:
        raise DataError(ctx.inp(cfg.paths.ann_dir), "holds no <name>_gen<g> network folder (run the train stages)")
    lti_file = ctx.inp(cfg.paths.linear_model)
    poles = linear_poles(LTIModel.load(lti_file).poles())
    models = [(name, gen, folder, stage_model(folder)) for name, gen, folder in folders]
    listed = [{"name": n, "generation": g, "folder": str(f.relative_to(ctx.root))} for n, g, f in folders]
    summary = {"models": listed, "linear_poles": poles}
    with stage_run(cfg, ctx) as log:
        for name, gen, folder, module in models:
            tags = {"folder": folder.relative_to(ctx.root), **module.spec["x"]}
            with log.child(checkpoint_name(name, gen), tags) as child:
                child.model(module, registered=name, alias=f"gen{gen}", tags={"generation": str(gen)})
                child.artifact(folder / "x.pt", "checkpoint")
                child.artifact(folder / "y.pt", "checkpoint")
        log.artifact(lti_file, "linear_model")
        log.metrics(pole_metrics(poles))
        path = ctx.out(cfg.paths.metrics_dir) / "register_models.json"
        write_json(path, summary)
        log.artifact(path)
    print(f"register_models: {len(folders)} network folders and the linear model ({len(poles)} poles)")
    return summary
