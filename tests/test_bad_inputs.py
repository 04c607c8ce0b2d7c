"""Bad input, table-driven, from the command line as a user meets it: each case exits non-zero with one
line naming the key or the file, and writes nothing.  Runs in a copy of the checkout (nothing generated,
so a stage that wrongly went ahead could not overwrite this project's files) with tiny models made here."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import copy_checkout, known_system
from ddtp.model.ann import AxisANN, ModelSpec, Scaling

PART = "# closed: true\nx_mm,y_mm\n0,0\n6,0\n6,4\n3,6\n0,4\n"


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    root = copy_checkout(tmp_path_factory.mktemp("checkout"))
    models = root / "tiny_models"
    known_system().save(models / "lti.json")
    for name, history in (("ann", 200), ("ann_h80", 80)):
        for axis in "xy":
            spec = ModelSpec("nl2", axis, history, [8, 4], 0.01, 400.0, 1)
            AxisANN(spec, Scaling([1e-3] * history, 0.0, 1e-6)).save(models / name / f"{axis}.pt")
    swapped = models / "ann_swapped"
    swapped.mkdir()
    (swapped / "x.pt").write_bytes((models / "ann" / "y.pt").read_bytes())
    (swapped / "y.pt").write_bytes((models / "ann" / "x.pt").read_bytes())
    (models / "ann_junk").mkdir()
    (models / "ann_junk" / "x.pt").write_bytes(b"\x00\x01junk" * 100)
    (models / "ann_junk" / "y.pt").write_bytes((models / "ann" / "y.pt").read_bytes())
    (models / "lti_junk.json").write_text('{"A": [[1, 2]], "B": "x"}')
    inputs = root / "inputs"
    inputs.mkdir()
    files = {
        "part.csv": PART,
        "empty.csv": "",
        "header_only.csv": "x_mm,y_mm\n",
        "nan.csv": PART.replace("6,4", "nan,4"),
        "inf.csv": PART.replace("6,4", "inf,4"),
        "units.csv": PART.replace("x_mm,y_mm", "x_furlong,y_furlong"),
        "text.csv": PART.replace("6,4", "six,four"),
        "one_column.csv": "x_mm\n0\n1\n2\n",
        "two_points.csv": "x_mm,y_mm\n0,0\n1,0\n",
        "figure_eight.csv": "# closed: true\nx_mm,y_mm\n0,0\n4,4\n4,0\n0,4\n",
        "huge.csv": PART.replace("6,", "6000,"),
        "broken.svg": "<svg xmlns='http://www.w3.org/2000/svg'><path d='M 0 0 L 10",
        "no_path.svg": "<svg xmlns='http://www.w3.org/2000/svg' width='10mm' height='10mm'></svg>",
    }
    for name, text in files.items():
        (inputs / name).write_text(text)
    (inputs / "junk.csv").write_bytes(bytes(range(256)) * 8)
    (inputs / "junk.svg").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200))
    h = np.ones((40, 40))
    np.save(inputs / "pile.npy", h)
    h_inf = h.copy()
    h_inf[3, 5] = np.inf
    np.save(inputs / "pile_inf.npy", h_inf)
    np.save(inputs / "pile_3d.npy", np.ones((4, 4, 4)))
    (inputs / "pile_junk.npy").write_bytes(b"not a numpy file at all")
    # a log the sysid stage reads: truncated, and one with a NaN
    log = pd.DataFrame({"t_s": np.arange(50) / 400.0, "r_x_m": np.zeros(50), "r_y_m": np.zeros(50)})
    log.to_parquet(inputs / "log.parquet")
    data = (inputs / "log.parquet").read_bytes()
    (root / "data/raw/experiments").mkdir(parents=True)
    (root / "data/raw/experiments/gen1.parquet").write_bytes(data[: len(data) // 2])
    return root


def contour(*args: str) -> list[str]:
    return [
        "stages/optimise_contour.py",
        "profile=smoke",
        "tracking.enabled=false",
        "contour.linear_model=tiny_models/lti.json",
        "contour.ann=tiny_models/ann",
        "contour.output_dir=out",
        *args,
    ]


def stage(name: str, *args: str) -> list[str]:
    return [f"stages/{name}.py", "profile=smoke", "tracking.enabled=false", *args]


# (case, command, what the one line must name)
CASES = [
    # ---- config: typos, types, ranges, choices, consistency
    ("unknown key", stage("geometry", "geometry.nope=1"), "geometry.nope"),
    ("unknown key with +", stage("geometry", "+geometry.colour=red"), "geometry.colour"),
    ("wrong type", stage("geometry", "plant.workspace.x_max_m=abc"), "plant.workspace.x_max_m"),
    ("zero length", stage("geometry", "geometry.letters.font_size_m=0"), "geometry.letters.font_size_m"),
    ("unknown profile", stage("geometry", "profile=huge"), "profile"),
    ("negative epochs", stage("train", "train.epochs=-1"), "train.epochs"),
    ("unknown log source", stage("experiments", "experiments.source=robot"), "experiments.source"),
    ("no log from the machine", stage("experiments", "experiments.source=machine"), "data/raw/machine/gen1.csv"),
    ("export of a set never made", stage("export_inputs", "experiments.set=gen7"), "gen7.parquet"),
    ("learning rate as text", stage("train", "train.learning_rate=fast"), "train.learning_rate"),
    ("a_max zero", contour("contour.path=inputs/part.csv", "optim.a_max_m_s2=0"), "optim.a_max_m_s2"),
    ("a_max beyond the machine", contour("contour.path=inputs/part.csv", "optim.a_max_m_s2=400"), "optim.a_max_m_s2"),
    ("receding horizon skipping inputs", contour("contour.path=inputs/part.csv", "optim.stage2.horizon_samples=11", "optim.stage2.horizon_commit_samples=12"), "optim.stage2.horizon_commit_samples"),
    ("input rate not dividing the loop", stage("excitation", "plant.input_rate_hz=333"), "plant.input_rate_hz"),
    ("workspace inside out", stage("excitation", "plant.workspace.x_min_m=0.5"), "plant.workspace.x_min_m"),
    ("not a choice", stage("sysid", "sysid.focus=both"), "sysid.focus"),
    ("step size above 1", stage("ilc_campaign", "ilc.settings.eta0=1.5"), "ilc.settings.eta0"),
    ("LiDAR step negative", stage("drone_terrain", "drone.lidar.step_m=-0.1"), "drone.lidar.step_m"),
    ("a stage in two experiments", stage("geometry", "tracking.experiments.ddtp-chapter-3=[geometry]"), "tracking.experiments"),
    ("report claim direction", stage("report", "report.claims=[{chapter: 2, ours: 'a:b', better: sideways}]"), "report.claims[0].better"),
    ("no part given", contour(), "contour.path"),
    ("part placed outside the workspace", contour("contour.path=inputs/part.csv", "contour.centre_m=[5.0,5.0]"), "contour.centre_m"),
    # ---- the user's part: malformed, tiny, degenerate, junk
    ("part file missing", contour("contour.path=inputs/absent.csv"), "absent.csv"),
    ("part file empty", contour("contour.path=inputs/empty.csv"), "empty.csv"),
    ("header only", contour("contour.path=inputs/header_only.csv"), "header_only.csv"),
    ("NaN in the part", contour("contour.path=inputs/nan.csv"), "nan.csv"),
    ("Inf in the part", contour("contour.path=inputs/inf.csv"), "inf.csv"),
    ("unknown units", contour("contour.path=inputs/units.csv"), "units.csv"),
    ("text for numbers", contour("contour.path=inputs/text.csv"), "text.csv"),
    ("one column", contour("contour.path=inputs/one_column.csv"), "one_column.csv"),
    ("two points", contour("contour.path=inputs/two_points.csv"), "two_points.csv"),
    ("self-intersecting", contour("contour.path=inputs/figure_eight.csv"), "figure_eight.csv"),
    ("larger than the workspace", contour("contour.path=inputs/huge.csv"), "huge.csv"),
    ("binary junk as CSV", contour("contour.path=inputs/junk.csv"), "junk.csv"),
    ("truncated SVG", contour("contour.path=inputs/broken.svg"), "broken.svg"),
    ("SVG without a path", contour("contour.path=inputs/no_path.svg"), "no_path.svg"),
    ("binary junk as SVG", contour("contour.path=inputs/junk.svg"), "junk.svg"),
    ("a folder as the part", contour("contour.path=inputs"), "inputs"),
    # ---- models that do not match
    ("linear model missing", contour("contour.path=inputs/part.csv", "contour.linear_model=tiny_models/none.json"), "none.json"),
    ("linear model junk", contour("contour.path=inputs/part.csv", "contour.linear_model=tiny_models/lti_junk.json"), "lti_junk.json"),
    ("ANN axes swapped", contour("contour.path=inputs/part.csv", "contour.ann=tiny_models/ann_swapped"), "ann_swapped"),
    ("ANN of another history", contour("contour.path=inputs/part.csv", "contour.ann=tiny_models/ann_h80"), "ann_h80"),
    ("ANN checkpoint junk", contour("contour.path=inputs/part.csv", "contour.ann=tiny_models/ann_junk"), "ann_junk"),
    # ---- data files of the stages
    ("truncated Parquet log", stage("sysid"), "gen1.parquet"),
    ("heightmap with Inf", stage("drone_terrain", "drone.terrain.source=file", "drone.terrain.file=inputs/pile_inf.npy"), "pile_inf.npy"),
    ("heightmap in 3-D", stage("drone_terrain", "drone.terrain.source=file", "drone.terrain.file=inputs/pile_3d.npy"), "pile_3d.npy"),
    ("heightmap junk", stage("drone_terrain", "drone.terrain.source=file", "drone.terrain.file=inputs/pile_junk.npy"), "pile_junk.npy"),
    ("sand pile capped above its crest", stage("drone_terrain", "drone.terrain.source=sand", "drone.terrain.sand.piles=[{start:[5,5],end:[5,5],height_m:1.0,cap_m:2.0}]"), "drone.terrain.sand.piles[0]"),
    ("sand without piles", stage("drone_terrain", "drone.terrain.source=sand", "drone.terrain.sand.piles=[]"), "drone.terrain.sand.piles"),
    ("scene not in conf/drone/scene", stage("drone_terrain", "drone/scene=moon"), "drone/scene"),
    ("scene name that is a path", stage("drone_terrain", "drone.scene=../x"), "drone.scene"),
    ("survey spacing negative", stage("drone_terrain", "drone.survey.spacing_m=-0.2"), "drone.survey.spacing_m"),
    ("survey band reversed", stage("drone_terrain", "drone.survey.compare_y_m=[30,10]"), "drone.survey.compare_y_m"),
    ("calibration without halls", stage("drone_calibration", "drone/scene=sand", "drone.calibration.halls=0"), "drone.calibration.halls"),
    ("calibration planner unknown", stage("drone_calibration", "drone/scene=sand", "drone.calibration.planners=[zigzag]"), "drone.calibration.planners"),
    ("random piles count reversed", stage("drone_calibration", "drone/scene=sand", "drone.calibration.piles.count=[5,2]"), "drone.calibration.piles.count"),
    ("random piles margin fills the hall", stage("drone_calibration", "drone/scene=sand", "drone.calibration.piles.margin_m=20"), "drone.calibration.piles"),
    ("survey spacing wider than the hall", stage("drone_terrain", "drone.survey.spacing_m=500"), "drone.survey.spacing_m"),
]  # fmt: skip


def refused(case: str, res, names: str) -> str:
    """The one line a refused command printed on stderr (asserted: non-zero exit, one line, naming ``names``)."""
    assert res.returncode != 0, f"{case}: accepted\n{res.stdout[-2000:]}"
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, f"{case}: {res.stderr[-3000:]}"
    assert lines[0].startswith("error: ") and names in lines[0], f"{case}: {lines[0]}"
    return lines[0]


def files_of(project) -> set:
    return {p for p in project.rglob("*") if p.is_file() and "__pycache__" not in p.parts}


@pytest.mark.parametrize("case, command, names", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_in_one_line_and_nothing_is_written(project, warm_python, case, command, names):
    """Each case as ``make repro`` runs a stage: forked from a warm interpreter (conftest.WarmPython; the
    next test checks that a cold ``python`` prints the same line)."""
    before = files_of(project)
    refused(case, warm_python.run(command, project), names)
    written = sorted(str(p.relative_to(project)) for p in files_of(project) - before if ".ddtp-cache" not in p.parts)
    assert written == [], f"{case}: wrote {written}"


# a case of each kind (config, part, model, data file) and of each stage script: from a cold python too
COLD = (
    *("unknown key", "NaN in the part", "ANN checkpoint junk", "heightmap junk", "calibration without halls"),
    *("negative epochs", "unknown log source", "input rate not dividing the loop", "not a choice"),
    *("export of a set never made", "step size above 1", "report claim direction"),
)


def test_the_cold_cases_cover_every_stage_script():
    scripts = {c[1][0] for c in CASES}
    assert {c[1][0] for c in CASES if c[0] in COLD} == scripts and set(COLD) <= {c[0] for c in CASES}


@pytest.mark.parametrize("case", COLD)
def test_a_cold_python_refuses_with_the_same_line(project, warm_python, case):
    """A case of each kind (config, part, model, data file) and of each stage script from a cold
    ``python`` as a user types it: the same exit code and the same one line as from the warm
    interpreter (whose server's start-up output a child does not see)."""
    _, command, names = next(c for c in CASES if c[0] == case)
    before = files_of(project)
    cold = subprocess.run([sys.executable, *command], cwd=project, capture_output=True, text=True, timeout=300)
    warm = warm_python.run(command, project)
    assert refused(case, cold, names) == refused(case, warm, names)
    assert cold.returncode == warm.returncode
    assert not [p for p in files_of(project) - before if ".ddtp-cache" not in p.parts]


def test_the_suite_has_thirty_distinct_cases():
    assert len({c[0] for c in CASES}) == len(CASES) >= 30
    assert len({tuple(c[1]) for c in CASES}) == len(CASES)
