"""The typed function behind each DVC stage: load inputs, call the library, write, log.

Every function has the signature ``run(cfg: Config, ctx: StageContext) -> dict`` and returns
its summary metrics; the stage scripts in ``stages/`` only hand them to :func:`ddtp.cli.stage_main`.
"""
