"""Structured configs: one dataclass per config group under ``conf/``.

Where the library has a settings type, it is the schema (``optim.stage1``/``stage2``: the
settings of :mod:`ddtp.optim.settings`; ``ilc.settings``: :class:`~ddtp.ilc.settings.ILCSettings`;
``drone.camera``/``lidar``/``flight``/``map``): its defaults are the values, written once, and the
YAML overrides only what it sets differently (``--cfg job`` prints every value).  The pipeline's
own groups below hold types and valid ranges only, never values: those values live in exactly
one YAML file under ``conf/`` (sizes in ``conf/profile/*.yaml``), so a schema default can never
shadow a YAML value.  Range checks are declared as field metadata (:func:`ddtp.bounds.bounded`
in the library) and enforced by :func:`ddtp.config.load.validate`:

- ``gt`` / ``ge`` / ``le``: numeric bounds (applied to every element of a list);
- ``choices``: allowed values;
- ``increasing``: a two-element ``[lo, hi]`` range with lo <= hi.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING

from ddtp.drone.flight import FlightSettings
from ddtp.drone.fusion import MapSettings
from ddtp.drone.lidar import Lidar
from ddtp.drone.localisation import Camera, FlightBox
from ddtp.drone.survey import SurveySettings
from ddtp.drone.terrain import RandomPiles, SandHall
from ddtp.drone.volume import VolumeSettings
from ddtp.ilc.settings import ILCSettings
from ddtp.machine import MachineLogs
from ddtp.model.architecture import Architecture
from ddtp.optim.settings import Stage1Settings, Stage2Settings
from ddtp.report.settings import ReportSettings


def _f(**meta: Any) -> Any:
    return field(default=MISSING, metadata=meta)


POS = {"gt": 0.0}
NONNEG = {"ge": 0.0}


# ---------------------------------------------------------------------------------- plant ----
@dataclass
class WorkspaceConfig:
    x_min_m: float = _f()
    x_max_m: float = _f()
    y_min_m: float = _f()
    y_max_m: float = _f()


@dataclass
class LimitsConfig:
    a_abs_max_m_s2: float = _f(**POS)
    a_recommended_m_s2: float = _f(**POS)
    v_recommended_m_s: float = _f(**POS)


@dataclass
class NoiseConfig:
    force_sigma_x_n: float = _f(**NONNEG)
    force_sigma_y_n: float = _f(**NONNEG)
    force_bandwidth_hz: float = _f(**POS)


@dataclass
class AxisConfig:
    mass_kg: float = _f(**POS)
    nominal_mass_kg: float = _f(**POS)
    force_max_n: float = _f(**POS)
    bandwidth_hz: float = _f(**POS)
    coulomb_n: float = _f(**NONNEG)
    stiction_n: float = _f(**NONNEG)
    stribeck_velocity_m_s: float = _f(**POS)
    viscous_n_s_m: float = _f(**NONNEG)
    drag_n_s2_m2: float = _f(**NONNEG)
    friction_smoothing_velocity_m_s: float = _f(**POS)
    cogging_amplitude_n: float = _f(**NONNEG)
    cogging_pitch_m: float = _f(**POS)
    cogging_phase_rad: float = _f()


@dataclass
class CalibrationConfig:
    """The twin's calibration targets (:mod:`ddtp.plant.calibration`, the thesis's values from its results file)."""

    letter: str = _f()
    duration_s: float = _f(**POS)
    time_rms_tolerance: float = _f(gt=0.0)
    letters_time_tolerance: float = _f(gt=0.0)
    repeatability_um: list[float] = _f(increasing=True, **POS)
    coupling_max_um: float = _f(**POS)
    a_max_pair: list[float] = _f(increasing=True, **POS)
    time_ratio_max: float = _f(**POS)
    lti_over_ann_min: float = _f(gt=1.0)
    ann_sigma_max_um: float = _f(**POS)
    repeat_runs: int = _f(ge=2)
    fail_on_miss: bool = _f()
    models_fail_on_miss: bool = _f()


@dataclass
class PlantConfig:
    control_rate_hz: int = _f(**POS)
    input_rate_hz: int = _f(**POS)
    log_rate_hz: int = _f(**POS)
    encoder_resolution_m: float = _f(**POS)
    velocity_filter_hz: float = _f(**POS)
    setpoint_delay_s: float = _f(**NONNEG)
    workspace: WorkspaceConfig = field(default_factory=WorkspaceConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    x: AxisConfig = field(default_factory=AxisConfig)
    y: AxisConfig = field(default_factory=AxisConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)


# ------------------------------------------------------------------------------- geometry ----
@dataclass
class LettersConfig:
    chars: str = _f()
    font_size_m: float = _f(**POS)
    origin_m: list[float] = _f()
    advance_m: float = _f(**POS)


@dataclass
class SparCutConfig:
    x_cut: float = _f(**POS)
    y_lo: float = _f()
    y_hi: float = _f()


@dataclass
class AirfoilConfig:
    chord_m: float = _f(**POS)
    leading_edge_m: list[float] = _f()
    max_spacing_m: float = _f(**POS)
    spar_cut: SparCutConfig = field(default_factory=SparCutConfig)


@dataclass
class TrainingShapesConfig:
    circle_radii_m: list[float] = _f(**POS)
    polygon_sides: list[int] = _f(ge=3)
    polygon_radii_m: list[float] = _f(**POS)
    spiral_turns: list[float] = _f(**POS)
    spiral_radii_m: list[float] = _f(**POS)
    margin_m: float = _f(**NONNEG)
    seed: int = _f(ge=0)


@dataclass
class KinematicsConfig:
    a_max_m_s2: float = _f(**POS)
    v_max_m_s: float = _f(**POS)
    ds_m: float = _f(**POS)
    letters_time_range_s: list[float] = _f(increasing=True, **POS)
    airfoil_time_range_s: list[float] = _f(increasing=True, **POS)


@dataclass
class GeometryConfig:
    letters: LettersConfig = field(default_factory=LettersConfig)
    airfoil: AirfoilConfig = field(default_factory=AirfoilConfig)
    training: TrainingShapesConfig = field(default_factory=TrainingShapesConfig)
    kinematics: KinematicsConfig = field(default_factory=KinematicsConfig)


# ----------------------------------------------------------------------------- excitation ----
@dataclass
class RandomMotionConfig:
    count: int = _f(ge=0)
    duration_s: list[float] = _f(increasing=True, **POS)
    v_max_m_s: list[float] = _f(increasing=True, **POS)
    a_max_m_s2: list[float] = _f(increasing=True, **POS)
    j_max_m_s3: list[float] = _f(increasing=True, **POS)
    retarget_s: list[float] = _f(increasing=True, **POS)
    margin_m: float = _f(**NONNEG)


@dataclass
class RegularMotionConfig:
    speeds_per_shape: int = _f(ge=0)
    speed_m_s: list[float] = _f(increasing=True, **POS)
    a_cap_m_s2: float = _f(**POS)
    max_duration_s: float = _f(**POS)
    laps: int = _f(ge=1)


@dataclass
class ExcitationConfig:
    seed: int = _f(ge=0)
    hold_s: float = _f(**NONNEG)
    random: RandomMotionConfig = field(default_factory=RandomMotionConfig)
    regular: RegularMotionConfig = field(default_factory=RegularMotionConfig)


@dataclass
class ExperimentsConfig:
    set: str = _f()
    source: str = _f(
        choices=("twin", "machine")
    )  # twin: run the inputs; machine: read <paths.machine_dir>/<set>.csv|parquet
    machine: MachineLogs = field(default_factory=MachineLogs)
    seed: int = _f(ge=0)
    batch_size: int = _f(ge=1)
    validation_fraction: float = _f(gt=0.0, lt=1.0)
    sample_figure_count: int = _f(ge=1)


# ---------------------------------------------------------------------------------- sysid ----
@dataclass
class SysidConfig:
    dataset: str = _f()
    order: int = _f(ge=1)
    block_rows: int = _f(ge=2)
    focus: str = _f(choices=("simulation", "prediction"))
    feedthrough: bool = _f()  # estimate D of (2.3); false: D = 0 (strictly causal, MATLAB n4sid's default)
    max_points: int = _f(ge=100)
    max_order_shown: int = _f(ge=1)


# ---------------------------------------------------------------------------------- model ----
@dataclass
class TrainConfig:
    generation: int = _f(ge=1)
    datasets: list[str] = _f()
    init_from: str | None = _f()
    init: str = _f(choices=("linear_fir", "random"))
    epochs: int = _f(ge=1)
    batch_size: int = _f(ge=1)
    learning_rate: float = _f(**POS)
    lr_decay: float = _f(gt=0.0, le=1.0)
    grad_clip: float = _f(ge=0.0)
    backward_precision: str = _f(choices=("bf16", "fp32"))  # the backward matrix products (ddtp.model.train)
    max_windows: int = _f(ge=1)
    eval_windows: int = _f(ge=1)
    seed: int = _f(ge=0)
    device: str = _f(choices=("auto", "cpu", "cuda"))
    continue_epochs: int = _f(ge=1)  # epochs when continuing from init_from (the retraining cycle)
    continue_learning_rate: float = _f(**POS)
    repeat: dict[str, int] = _f()  # log set -> times each of its trajectories counts


@dataclass
class RetrainConfig:
    generation: int = _f(ge=2)
    shapes: list[str] = _f()
    a_max_m_s2: list[float] = _f(**POS)
    include_stage1: bool = _f()


@dataclass(kw_only=True)
class Stage1Config(Stage1Settings):
    """Stage 1's solver settings and how the pipeline sizes each instance (ddtp.optim.two_stage)."""

    point_spacing_tolerances: float = _f(**POS)  # N = ceil(S / (this * mu)) + 1
    smoothness_weight: float = _f(**NONNEG)  # w (N - 2) of (2.8a)


@dataclass
class ResultsConfig:
    shapes: list[str] = _f()
    ann: str = _f()
    seed: int = _f(ge=0)
    table_a_max: list[float] = _f(**POS)
    figure_a_max: float = _f(**POS)  # Figs 2.9 and 2.10b: the airfoil at this a_max (a value of tradeoff.a_max)


@dataclass
class TradeoffConfig:
    a_max: list[float] = _f(**POS)
    baseline_duration_range_s: list[float] = _f(increasing=True, **POS)
    baseline_points: int = _f(ge=2)


@dataclass
class HorizonStudyConfig:
    n_points: int = _f(ge=4)
    tolerance_m: float = _f(**POS)
    horizons: list[int] = _f(ge=4)


@dataclass
class AblationConfig:
    shapes: list[str] = _f()
    a_max: list[float] = _f(**POS)
    variants: dict[str, Any] = field(default_factory=dict)  # name -> the optim settings it changes
    max_iterations: int = _f(ge=1)  # stage 1's IPOPT budget in every variant (ours keeps optim.stage1's)


@dataclass
class OptimConfig:
    tolerance_m: float = _f(**POS)
    a_max_m_s2: float = _f()  # > 0 and <= plant.limits.a_abs_max_m_s2, checked with a clear message
    v_max_m_s: float = _f(**POS)
    input_limit_margin: float = _f(gt=0.0, le=1.0)
    settle_s: float = _f(**NONNEG)
    stage1: Stage1Config = field(default_factory=Stage1Config)
    stage2: Stage2Settings = field(default_factory=Stage2Settings)
    results: ResultsConfig = field(default_factory=ResultsConfig)
    tradeoff: TradeoffConfig = field(default_factory=TradeoffConfig)
    horizon_study: HorizonStudyConfig = field(default_factory=HorizonStudyConfig)
    ablation: AblationConfig = field(default_factory=AblationConfig)


@dataclass
class ContourConfig:
    path: str | None = _f()
    units: str | None = _f()
    closed: bool | None = _f()
    centre_m: list[float] | None = _f()
    margin_m: float = _f(**NONNEG)
    linear_model: str = _f()
    ann: str | None = _f()
    run_on_twin: bool = _f()
    seed: int = _f(ge=0)
    output_dir: str = _f()


@dataclass
class BenchStage2Config:
    shapes: list[str] = _f()
    a_max_m_s2: float = _f(**POS)
    tolerance: float = _f(gt=0.0, le=1.0)  # "within 1 % of the best objective"
    report: str = _f()  # reports/<report>.md and metrics/<report>.json


@dataclass
class BenchStage1Config:
    shape: str = _f()
    a_max_m_s2: float = _f(**POS)
    points: list[int] = _f(ge=8)  # N of (2.8) timed, one solve each


@dataclass
class BenchmarksConfig:
    twin_batch_sizes: list[int] = _f(ge=1)
    seed: int = _f(ge=0)
    stage1: BenchStage1Config = field(default_factory=BenchStage1Config)
    ipopt_max_cpu_s: float = _f(**POS)
    stage2: BenchStage2Config = field(default_factory=BenchStage2Config)


# ----------------------------------------------------------------------------------- ilc ----
@dataclass
class IlcProcessConfig:
    seed: int = _f(ge=0)
    model: str | None = None
    disturbance_um: float | None = None


@dataclass
class IlcInitsConfig:
    a_max_bracket: list[float] = _f(increasing=True, **POS)
    search_iterations: int = _f(ge=0)
    stage2: dict[str, str] = _f()


@dataclass
class IlcTableConfig:
    logs: list[str] = _f()
    max_acceleration_m_s2: float = _f(**POS)


@dataclass
class IlcStaircaseConfig:
    l0_m: float = _f(**POS)
    l0_in_range_m: float = _f(**POS)
    relative_range: float = _f(**POS)
    points: int = _f(ge=3)


@dataclass
class IlcCampaignConfig:
    process: str = _f(choices=("nl2", "twin"))
    duration: str = _f()
    inits: list[str] = _f()
    gradients: list[str] = _f()
    iterations: int = _f(ge=1)
    c: list[float] = _f(**NONNEG)


@dataclass
class IlcConfig:
    shape: str = _f()
    durations_s: dict[str, float] = _f()
    settings: ILCSettings = MISSING  # no default: the machine's rate and workspace come from conf/ilc (the plant)
    processes: dict[str, IlcProcessConfig] = _f()
    seeds: list[int] = _f(**NONNEG)  # every run once per noise stream s (spawn key s of the process's seed)
    gradients: dict[str, Any] = _f()  # name -> {_target_: a ddtp.ilc.gradients loader, path, its arguments}
    inits: IlcInitsConfig = field(default_factory=IlcInitsConfig)
    table_3_1: IlcTableConfig = field(default_factory=IlcTableConfig)
    staircase: IlcStaircaseConfig = field(default_factory=IlcStaircaseConfig)
    campaign: str = _f()
    campaigns: dict[str, IlcCampaignConfig] = _f()


# --------------------------------------------------------------------------------- drone ----
@dataclass
class DroneConeConfig:
    radius_m: float = _f(**POS)
    repose_deg: float = _f(gt=0.0, le=89.0)
    spacing_m: float = _f(**POS)
    margin_m: float = _f(**NONNEG)


@dataclass
class DroneTerrainConfig:
    source: str = _f(choices=("dem", "file", "cone", "sand"))
    scale: float = _f(**POS)
    vertical_scale: float = _f(**POS)  # dem, file: heights times this besides
    file: str | None = _f()  # source: file
    file_spacing_m: float = _f(**POS)
    cone: DroneConeConfig = field(default_factory=DroneConeConfig)
    sand: SandHall = field(default_factory=SandHall)  # source: sand (ddtp.drone.terrain.sand_piles)


@dataclass
class DronePanelConfig:
    y: list[float] = _f(increasing=True)
    z: list[float] = _f(increasing=True)
    ny: int = _f(ge=1)
    nz: int = _f(ge=1)


@dataclass
class DroneFeaturesConfig:
    wall_x_m: float = _f()
    panels: list[DronePanelConfig] = _f()


@dataclass
class DroneLocalisationConfig:
    altitude_m: float = _f(**POS)
    yaw_rad: float = _f()
    lattice_m: float = _f(**POS)
    tau: float = _f(**NONNEG)
    box: FlightBox = MISSING  # conf/drone: the hall's, no default
    no_fly: list[list[float]] = _f()


@dataclass
class DroneBudgetConfig:
    steps: int = _f()
    snapshot_steps: list[int] = _f()


@dataclass
class DroneSquareWaveConfig:
    rect: list[float] = _f()
    legs: int = _f(ge=2)


@dataclass
class DroneSearchConfig:
    headings: int = _f(ge=3)
    horizon: int | None = None
    beam: int | None = None


@dataclass
class DronePredictorConfig:
    positions: int = _f(ge=1)
    beams: int = _f(ge=2)


@dataclass
class DronePlannersConfig:
    square_wave: DroneSquareWaveConfig = field(default_factory=DroneSquareWaveConfig)
    greedy: DroneSearchConfig = field(default_factory=DroneSearchConfig)
    receding_horizon: DroneSearchConfig = field(default_factory=DroneSearchConfig)
    predictor: DronePredictorConfig = field(default_factory=DronePredictorConfig)


@dataclass
class DroneCalibrationConfig:
    """The drone_calibration stage: sigma^V's calibration over random halls (ddtp.drone.campaign.fly_halls)."""

    halls: int = _f(ge=1)
    seed: int = _f()
    planners: list[str] = _f(choices=("square_wave", "greedy", "receding_horizon"))
    piles: RandomPiles = field(default_factory=RandomPiles)


@dataclass
class DroneConfig:
    scene: str = _f(name=True)  # conf/drone/scene/<scene>.yaml; its files go to <drone_dir>/<scene>/
    scenes: list[str] = _f(name=True)  # the scenes drone_report tabulates (dvc.yaml runs each)
    terrain: DroneTerrainConfig = field(default_factory=DroneTerrainConfig)
    camera: Camera = field(default_factory=Camera)
    features: DroneFeaturesConfig = field(default_factory=DroneFeaturesConfig)
    localisation: DroneLocalisationConfig = field(default_factory=DroneLocalisationConfig)
    flight: FlightSettings = field(default_factory=FlightSettings)
    lidar: Lidar = field(default_factory=Lidar)
    map: MapSettings = field(default_factory=MapSettings)
    volume: VolumeSettings = field(default_factory=VolumeSettings)  # the calibrated estimator (ddtp.drone.volume)
    survey: SurveySettings = field(default_factory=SurveySettings)  # the independent survey (ddtp.drone.survey)
    calibration: DroneCalibrationConfig = field(default_factory=DroneCalibrationConfig)
    budget: DroneBudgetConfig = field(default_factory=DroneBudgetConfig)
    start_xy: list[float] = _f()
    planners: DronePlannersConfig = field(default_factory=DronePlannersConfig)
    planner: str = _f(choices=("square_wave", "greedy", "receding_horizon"))
    seeds: list[int] = _f()


# ------------------------------------------------------------------------------ tracking -----
@dataclass
class TrackingConfig:
    enabled: bool = _f()
    deferred: bool = _f()  # a single run is written to MLflow by a detached process (ddtp.tracking)
    experiment: str = _f()  # the runs of a stage that no chapter's experiment lists
    experiments: dict[str, list[str]] = field(default_factory=dict)  # experiment -> its stages (one per chapter)
    datasets: bool = _f()  # log each stage's data inputs (its DVC deps) as MLflow datasets
    db_file: str = _f()
    artifact_dir: str = _f()


@dataclass
class PathsConfig:
    airfoil_dat: str = _f()
    thesis_results: str = _f()
    thesis_figures: str = _f()
    geometry: str = _f()
    inputs_dir: str = _f()
    logs_dir: str = _f()
    machine_dir: str = _f()  # your machine's logs, read when experiments.source is machine
    exports_dir: str = _f()  # input sets as CSV for your machine (stages/export_inputs.py)
    linear_model: str = _f()
    results_dir: str = _f()
    ilc_dir: str = _f()
    drone_dir: str = _f()
    ann_dir: str = _f()
    ann_nl1: str = _f()  # the final networks of the retraining cycle
    ann_nl2: str = _f()
    figures_dir: str = _f()
    tables_dir: str = _f()
    metrics_dir: str = _f()
    reports_dir: str = _f()
    report_md: str = _f()
    report_html: str = _f()
    report_json: str = _f()


@dataclass
class Config:
    """The composed configuration of every stage (``conf/config.yaml``)."""

    profile_name: str = _f(choices=("smoke", "default", "full"))
    workers: int = _f(ge=0)  # processes a stage may run its independent pieces on (ddtp.parallel); 0: one per core
    threads: int = _f(ge=0)  # torch and BLAS threads per process (ddtp.parallel.set_threads); 0: its share of the cores
    paths: PathsConfig = field(default_factory=PathsConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    excitation: ExcitationConfig = field(default_factory=ExcitationConfig)
    experiments: ExperimentsConfig = field(default_factory=ExperimentsConfig)
    sysid: SysidConfig = field(default_factory=SysidConfig)
    model: Architecture = (
        MISSING  # the library's type (ddtp.model.architecture), no defaults: conf/model/<name>.yaml sets each
    )
    train: TrainConfig = field(default_factory=TrainConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    retrain: RetrainConfig = field(default_factory=RetrainConfig)
    contour: ContourConfig = field(default_factory=ContourConfig)
    benchmarks: BenchmarksConfig = field(default_factory=BenchmarksConfig)
    ilc: IlcConfig = field(default_factory=IlcConfig)
    drone: DroneConfig = field(default_factory=DroneConfig)
    report: ReportSettings = field(default_factory=ReportSettings)
