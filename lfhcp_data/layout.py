"""Every artefact's folder and file names, in one module that imports nothing, so every layer may use it.

A run store holds one folder per stage (named after the stage), each with its outputs and the
store's markers; a published dataset, a planner folder and an evaluation folder are artefact
folders of their own. A name is spelled here once; code everywhere else refers to these constants.
Tables that two stages both call ``windows.parquet`` have distinct constant names, after what their
rows are.
"""

from __future__ import annotations

# Markers and bookkeeping of every artefact folder (run-store stage folders and standalone ones).
MANIFEST = "manifest.json"  # the folder's StageManifest, written just before the completion marker
COMPLETE = "_COMPLETE"  # completion marker, holding the fingerprint; written last
BUILDING = "_BUILDING"  # the fingerprint the folder is being built for (partial work may be resumed)
KIND = "_KIND"  # what made the folder: the stage or the command (evaluate, train-planner); another command never takes it
SCRATCH = (
    "_scratch"  # resumable work in progress: kept for its fingerprint, never an output, dropped at commit
)
TMP_PREFIX = ".tmp-"  # prefix of files and folders not yet renamed into place
MARKERS = frozenset({MANIFEST, COMPLETE, BUILDING, KIND})

# The run store's own files, beside the stage folders.
LOCK = ".lock"  # run-wide lock: the PID (or, on a URL, the lease) of the process that owns the run
RUN_PIPELINE = "pipeline.json"  # the pipeline the run was made with (RunPipeline)

# Stage folders and their outputs, in pipeline order.
INGEST = "ingest"
ODOMETRY_TABLE = "odometry.parquet"  # one typed 50 Hz row per odometry step

WINDOW = "window"
WINDOW_ARRAYS = "windows.zarr"  # per-window plan arrays and the B-spline basis
WINDOW_INDEX = "index.parquet"  # one row per window

HALLUCINATE = "hallucinate"
HALLUCINATOR_MODEL = "model.pt"  # the trained h_psi
HALLUCINATE_LOG = "training_log.parquet"  # one row per epoch
RECONSTRUCTIONS = "reconstructions.zarr"  # phase-1 and phase-2 reconstructions for the report
HALLUCINATE_CHECKPOINT = "checkpoint.pt"  # resumable training state, removed once training ends

FILTER = "filter"
FILTER_DRAWS = "windows.parquet"  # one row per (window, draw): losses and verdict
CRITICAL_POINTS = "critical_points.parquet"  # one row per kept critical point

SAMPLE = "sample"
SAMPLE_SEQUENCES = "sequences.parquet"  # one row per candidate sequence
SAMPLE_OBSTACLES = "obstacles.parquet"  # one row per obstacle motion law
SAMPLE_OUTCOMES = "windows.parquet"  # one row per window: sequences made or why none

RENDER = "render"  # a dataset folder of format v1 minus dataset.json, the card and the report

COVERAGE = "coverage"
COVERAGE_DOCUMENT = "coverage.json"  # the Coverage document
COVERAGE_TABLE = "coverage.parquet"  # one row per component subset

REPORT = "report"
REPORT_PAGE = "report.html"

# A dataset of format v1 (a published version, and a run's render folder).
DATASET_JSON = "dataset.json"  # DatasetInfo; written last: its presence means "complete"
DATASET_ZARR = "dataset.zarr"
SAMPLES_FILE = "samples.parquet"
MANIFEST_FILE = "manifest.parquet"  # one row per file: path, bytes, sha256
README_FILE = "README.md"  # the dataset card
REPORT_FILE = REPORT_PAGE  # the run's report, copied beside the data
#: A published version lives at ``<DEST>/<version>/``.
VERSION_FOLDER = "{dest}/{version}"
PUBLISH_CLAIM = ".lfhcp-publish.json"  # a publish in progress: its fingerprint and every file it writes

# An evaluation folder (lfhcp-data evaluate): an artefact folder of its own.
EVALUATION_EPISODES = "episodes.parquet"  # one row per episode
EVALUATION_TRAJECTORIES = "trajectories.parquet"  # every episode's robot state at the control rate
EVALUATION_SUMMARY = "summary.json"  # rates and means per planner and tier
EVALUATION_WORLDS = "worlds.json"  # the worlds evaluated, in the worlds format
EVALUATION_PAGE = "page.html"  # the self-contained page
