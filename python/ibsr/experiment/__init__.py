"""The experiment protocol: many seeded runs per condition, their metrics and files.

One *condition* of an experiment is one scene x task x learner x parameter setting, run
``n_runs`` times with independent seeds. The runs themselves execute in Rust, in parallel,
with the GIL released (``ibsr._core.run_experiment``); this package turns their records into
the metrics of the paper's Table 1 with 95 % bootstrap confidence intervals over runs, and
writes the files of ``ibsr reproduce`` / ``ibsr sweep``.

Metric definitions (per run first, then mean and 95 % percentile-bootstrap CI over runs):

``mean_average_reward``
    The paper's "average reward" is the running mean of the reward from step 0 of an
    episode. Its final value is the episode's mean reward per step. A run's figure is the
    mean of that final value over the run's episodes (all episodes have equal length, so it
    is also the run's mean reward per step). ``per_episode`` keeps it episode by episode.
``success_rate``
    The fraction of the run's episodes in which the goal was reached.
``first_goal_step``
    The step (0-based, within the episode) at which the goal was first reached, averaged
    over the episodes that reached it; runs that never reached it are left out, and ``n``
    says how many runs were used (``null`` when none reached it).
``collisions``, ``path_length``, ``traps``
    Per-episode means of the run's collision steps, distance driven (m) and detected
    "stay/argmax trap" events (when the run records carry them).
``localisation_error``
    For a task whose ``pose_source`` is not ``truth``: the per-episode mean, over the
    simulated steps, of the distance (m) from the estimated to the true position (absent
    for the truth, docs/design.md §6.2).
``cpu_time_per_step_s``
    CPU time of the run's thread (``CLOCK_THREAD_CPUTIME_ID``), measured in Rust around the
    learner and the simulator, divided by the number of steps actually simulated
    (``learner``, ``simulator``, ``total``). Other threads and a loaded machine do not
    inflate it.
``wall_time_per_step_s``
    The same sections timed with the wall clock (which a loaded machine does inflate).

Seeds: every condition of one experiment gets the same base seed, and run ``i`` of a
condition derives its own seed from (base seed, i) in Rust, so the learners of a scene are
compared on paired runs and ``--seed S`` reproduces every run bit for bit.

The modules, one concern each: :mod:`~ibsr.experiment.settings` (the arguments of
:func:`reproduce` and :func:`sweep`), :mod:`~ibsr.experiment.config` (learner and task
configurations, parameter grids), :mod:`~ibsr.experiment.scenes`,
:mod:`~ibsr.experiment.records` (run records as arrays and rows),
:mod:`~ibsr.experiment.metrics`, :mod:`~ibsr.experiment.condition` (running one condition),
:mod:`~ibsr.experiment.tables`, :mod:`~ibsr.experiment.writers` (JSON and CSV files),
:mod:`~ibsr.experiment.parquet` (the CSV tables' Parquet twins, with the optional pyarrow;
optional extras are imported by :mod:`~ibsr.experiment.extras`),
:mod:`~ibsr.experiment.progress`, :mod:`~ibsr.experiment.environment` (the versions on
record), and the two experiments :mod:`~ibsr.experiment.comparison` (``reproduce``) and
:mod:`~ibsr.experiment.parameter_sweep` (``sweep``). The paper's claims as predicates are
:mod:`~ibsr.experiment.claims` (their per-run measures
:mod:`~ibsr.experiment.claim_measures`), the readings of its gaps
:mod:`~ibsr.experiment.reconstructions`, and ``ibsr claims`` runs them
(:mod:`~ibsr.experiment.claims_study`, its arguments and result
:mod:`~ibsr.experiment.claims_settings`; files :mod:`~ibsr.experiment.claim_report`,
:mod:`~ibsr.experiment.claim_figures`). ``ibsr robustness`` sweeps odometry noise, the pose
source, obstacle density and moving obstacles one factor at a time
(:mod:`~ibsr.experiment.robustness`; its factors and levels
:mod:`~ibsr.experiment.robustness_plan`, its arguments
:mod:`~ibsr.experiment.robustness_settings`, its files
:mod:`~ibsr.experiment.robustness_report`). Figures are :mod:`ibsr.plots`.

Beyond one machine: an experiment's units (one seeded run of one condition,
:mod:`~ibsr.experiment.units`, run by :mod:`~ibsr.experiment.worker`) go into its run store
(:mod:`~ibsr.experiment.store`, ``runs.sqlite``) as they finish, run by a backend
(:mod:`~ibsr.experiment.backends`: in-process threads, or Ray tasks,
:mod:`~ibsr.experiment.ray_backend`) under the driver of :mod:`~ibsr.experiment.study`;
every file is built from the store, which is what makes ``--resume`` and ``ibsr report``
(:mod:`~ibsr.experiment.report`) work.
"""

from ibsr.experiment.backends import LocalBackend
from ibsr.experiment.claims import CLAIMS, ClaimSpec, Test, evaluate_claims
from ibsr.experiment.claims_settings import ClaimsArgs, ClaimsStudy
from ibsr.experiment.claims_study import run_claims
from ibsr.experiment.comparison import ReproduceResult, reproduce, write_reproduce_report
from ibsr.experiment.condition import ConditionResult, run_condition
from ibsr.experiment.config import (
    learner_config,
    parameter_grid,
    parse_param_spec,
    parse_task_params,
    parse_value,
    task_config,
)
from ibsr.experiment.environment import environment_info
from ibsr.experiment.metrics import (
    CURVE_RESAMPLES,
    best_run,
    curve_bands,
    per_run_metrics,
    summarize_condition,
)
from ibsr.experiment.parameter_sweep import SWEEP_METRICS, SweepResult, sweep, write_sweep_report
from ibsr.experiment.progress import RunProgress
from ibsr.experiment.records import RunArrays, episode_columns, episodes_rows, stack_runs
from ibsr.experiment.report import report
from ibsr.experiment.robustness import robustness
from ibsr.experiment.robustness_report import RobustnessResult
from ibsr.experiment.robustness_settings import RobustnessArgs
from ibsr.experiment.scenes import (
    check_scenes,
    describe_builtin_scenes,
    draw_builtin_scenes,
    load_scene,
    scene_geometry,
    scene_label,
)
from ibsr.experiment.settings import (
    DEFAULT_RUNS,
    PAPER_LEARNERS,
    PAPER_SCENES,
    ReproduceArgs,
    SweepArgs,
    run_name,
)
from ibsr.experiment.store import STORE_FILE, ConfigMismatchError, RunStore
from ibsr.experiment.study import make_backend, open_store, plan_chunks, run_study
from ibsr.experiment.tables import markdown_table, sweep_table
from ibsr.experiment.units import Chunk, ConditionSpec, Protocol, StudyError, UnitError
from ibsr.experiment.writers import write_csv, write_curves_csv, write_json, write_text

__all__ = [
    "CLAIMS",
    "CURVE_RESAMPLES",
    "DEFAULT_RUNS",
    "PAPER_LEARNERS",
    "PAPER_SCENES",
    "STORE_FILE",
    "SWEEP_METRICS",
    "Chunk",
    "ClaimSpec",
    "ClaimsArgs",
    "ClaimsStudy",
    "ConditionResult",
    "ConditionSpec",
    "ConfigMismatchError",
    "LocalBackend",
    "Protocol",
    "ReproduceArgs",
    "ReproduceResult",
    "RobustnessArgs",
    "RobustnessResult",
    "RunArrays",
    "RunProgress",
    "RunStore",
    "StudyError",
    "SweepArgs",
    "SweepResult",
    "Test",
    "UnitError",
    "best_run",
    "check_scenes",
    "curve_bands",
    "describe_builtin_scenes",
    "draw_builtin_scenes",
    "environment_info",
    "episode_columns",
    "episodes_rows",
    "evaluate_claims",
    "learner_config",
    "load_scene",
    "make_backend",
    "markdown_table",
    "open_store",
    "parameter_grid",
    "parse_param_spec",
    "parse_task_params",
    "parse_value",
    "per_run_metrics",
    "plan_chunks",
    "report",
    "reproduce",
    "robustness",
    "run_claims",
    "run_condition",
    "run_name",
    "run_study",
    "scene_geometry",
    "scene_label",
    "stack_runs",
    "summarize_condition",
    "sweep",
    "sweep_table",
    "task_config",
    "write_csv",
    "write_curves_csv",
    "write_json",
    "write_reproduce_report",
    "write_sweep_report",
    "write_text",
]
