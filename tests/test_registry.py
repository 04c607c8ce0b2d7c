"""ddtp.registry: a generation's networks as one PyTorch model, registered in MLflow and loaded back."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from conftest import known_system, smoke_config, toy_model
from ddtp.cli import StageContext
from ddtp.errors import ModelFileError
from ddtp.registry import StageModel, checkpoint_folders, linear_poles, pole_metrics, stage_model
from ddtp.tracking import stage_run


def pair_folder(root, name="nl2_gen1"):
    folder = root / name
    folder.mkdir(parents=True)
    for axis, seed in (("x", 0), ("y", 1)):
        m = toy_model(seed)
        m.spec = dataclasses.replace(m.spec, axis=axis)
        m.save(folder / f"{axis}.pt")
    return folder


def trajectory(n=200):
    t = np.linspace(0.0, 1.0, n)
    return np.stack([1e-3 * np.sin(3 * t), 2e-3 * t**2], axis=1)


def test_the_module_predicts_what_each_axis_predicts(tmp_path):
    folder = pair_folder(tmp_path)
    model = stage_model(folder)
    r = trajectory()
    got = model(torch.as_tensor(r)).numpy()
    x, y = model.axes
    assert got.shape == (200, 2)
    np.testing.assert_allclose(got[:, 0], x.predict(r[:, 0])[0])
    np.testing.assert_allclose(got[:, 1], y.predict(r[:, 1])[0])
    assert not np.allclose(got[:, 0], r[:, 0])  # a lagging stage, not the identity
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        model(torch.zeros(10, 3))


def test_a_folder_with_the_axes_swapped_is_refused(tmp_path):
    folder = pair_folder(tmp_path)
    (folder / "x.pt").rename(tmp_path / "x.pt")
    (folder / "y.pt").rename(folder / "x.pt")
    (tmp_path / "x.pt").rename(folder / "y.pt")
    with pytest.raises(ModelFileError, match="axis"):
        stage_model(folder)


def test_checkpoint_folders_in_generation_order(tmp_path):
    for name in ("nl2_gen3", "nl2_gen10", "nl1_gen3", "nl2_gen1", "notes", "nl2_genx"):
        (tmp_path / name).mkdir()
    assert [(n, g) for n, g, _ in checkpoint_folders(tmp_path)] == [
        ("nl1", 3),
        ("nl2", 1),
        ("nl2", 3),
        ("nl2", 10),
    ]
    assert list(checkpoint_folders(tmp_path / "absent")) == []


def test_linear_poles_of_a_known_system():
    poles = linear_poles(np.linalg.eigvals(known_system().A))
    assert [round(p["hz"], 6) for p in poles] == [6.0, 6.0, 9.0, 9.0]
    assert all(p["damping"] == pytest.approx(0.7) for p in poles)
    m = pole_metrics(poles)
    assert (
        len(m) == 8 and m["linear_pole_3_hz"] == pytest.approx(9.0) and m["linear_pole_0_damping"] == pytest.approx(0.7)
    )


def test_registered_and_loaded_back_from_mlflow(tmp_path, monkeypatch):
    import mlflow.pytorch
    from mlflow.tracking import MlflowClient

    folder = pair_folder(tmp_path / "models")
    cfg = smoke_config()
    cfg = dataclasses.replace(cfg, tracking=dataclasses.replace(cfg.tracking, deferred=False))
    ctx = StageContext("register_models", tmp_path, tmp_path)
    for gen in (1, 2):
        with stage_run(cfg, ctx) as log, log.child(f"nl2_gen{gen}") as child:
            child.model(
                StageModel(*stage_model(folder).axes),
                registered="nl2",
                alias=f"gen{gen}",
                tags={"generation": str(gen)},
            )
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri)
    versions = sorted(client.search_model_versions("name='nl2'"), key=lambda v: int(v.version))
    assert [int(v.version) for v in versions] == [1, 2] and [v.tags["generation"] for v in versions] == ["1", "2"]
    assert int(client.get_model_version_by_alias("nl2", "gen2").version) == 2
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)  # not mlflow.set_tracking_uri: it outlives the test
    loaded = mlflow.pytorch.load_model("models:/nl2@gen1")
    r = torch.as_tensor(trajectory())
    np.testing.assert_array_equal(loaded(r).numpy(), stage_model(folder)(r).numpy())
    run = client.get_run(versions[0].run_id)  # the version links to the generation's run, whose duration is its own
    assert run.info.run_name == "nl2_gen1" and run.info.status == "FINISHED"
