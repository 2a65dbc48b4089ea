"""experiments/compare_table.py: the LfH-CP against Dyna-LfLH tables from a hand-made compare.sh OUT."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

FOUR = ["r", "theta", "s", "psi"]
SCRIPT = Path(__file__).resolve().parents[2] / "experiments" / "compare_table.py"


def load_script():
    """The script as a module (registered, as its dataclasses need)."""
    if "compare_table" not in sys.modules:
        spec = importlib.util.spec_from_file_location("compare_table", SCRIPT)
        module = importlib.util.module_from_spec(spec)
        sys.modules["compare_table"] = module
        spec.loader.exec_module(module)
    return sys.modules["compare_table"]


def write(path: Path, document: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document))


def a_run(out: Path, name: str, hallucinate: dict, coverage: dict | None) -> None:
    write(out / "runs" / name / "pipeline.json", {"pipeline": name, "config": {"hallucinate": hallucinate}})
    if coverage is not None:
        write(out / "runs" / name / "coverage" / "coverage.json", coverage)


def a_planner(base: Path, name: str, render: str) -> str:
    write(base / "out" / "planners" / name / "config.json", {"datasets": [{"url": render}]})
    return f"out/planners/{name}"


def rate(count: int, n: int, low: float, high: float) -> dict:
    return {"count": count, "rate": count / n, "low": low, "high": high}


def tier(group: str, n: int, success: int, collision: int) -> dict:
    return {
        "group": group,
        "episodes": n,
        "success": rate(success, n, 0.1, 0.47),
        "collision": rate(collision, n, 0.2, 0.6),
        "timeout": rate(n - success - collision, n, 0.05, 0.3),
    }


def test_the_tables_read_methods_from_the_records_and_put_the_paper_beside_them(tmp_path: Path):
    out = tmp_path / "out"
    a_run(
        out,
        "paper-h0",
        {"seed": 0},  # no method key: lfh-cp
        {
            "sequences": 1000,
            "subsets": [{"components": FOUR, "dcs": 40.0}, {"components": ["r"], "dcs": 100.0}],
            "authors_frame": {
                "subsets": [
                    {"components": FOUR, "dcs": 50.0, "paper": 62.21, "paper_dyna_lflh": 11.05},
                    {"components": ["r"], "dcs": 100.0, "paper": 100.0, "paper_dyna_lflh": 89.47},
                ]
            },
        },
    )
    a_run(
        out,
        "dyna-lflh-h0",
        {"method": "dyna-lflh", "seed": 0},
        {
            "sequences": 300,
            "subsets": [{"components": FOUR, "dcs": 8.0}, {"components": ["r"], "dcs": 90.0}],
            "authors_frame": {
                "column": "dyna-lflh",
                "subsets": [
                    {"components": FOUR, "dcs": 12.5, "paper": None, "paper_dyna_lflh": 11.05},
                    {"components": ["r"], "dcs": 95.0, "paper": None, "paper_dyna_lflh": 89.47},
                ],
            },
        },
    )
    a_run(out, "paper-h1", {"seed": 1}, None)  # coverage not finished
    paper = [
        a_planner(tmp_path, f"paper-h0-t{s}", str(out / "runs" / "paper-h0" / "render")) for s in range(3)
    ]
    dyna = a_planner(
        tmp_path, "dyna-lflh-h0-t0", "out/runs/dyna-lflh-h0/render"
    )  # relative: resolved on base
    learned = [
        {"planner": p, "kind": "learned", "groups": [], "training_seed": i} for i, p in enumerate(paper)
    ]
    summary = {
        "worlds": 60,
        "trials": 2,
        "seed": 0,
        "worlds_source": "dynabarn-like",
        "intervals": "Wilson 95 %",
        "planners": [
            *learned,
            {"planner": dyna, "kind": "learned", "training_seed": 0, "groups": [tier("all", 8, 1, 5)]},
            {"planner": "straight", "kind": "straight", "groups": [tier("all", 8, 0, 8)]},
            {"planner": "oracle", "kind": "oracle", "privileged": True, "groups": [tier("all", 8, 7, 1)]},
        ],
        "seed_groups": [
            {
                "label": "out/planners/paper-h0-t*",
                "planners": paper,
                "seeds": [0, 1, 2],
                "groups": [
                    {**tier("easy", 12, 3, 6), "seed_success": [0.25, 0.25, 0.25], "mean": 0.25, "sd": 0.0},
                    {**tier("all", 24, 6, 10), "seed_success": [0.1, 0.2, 0.3], "mean": 0.2, "sd": 0.1},
                ],
            }
        ],
    }
    write(out / "evaluation" / "summary.json", summary)

    text = load_script().tables(out, tmp_path)
    lines = text.splitlines()
    assert lines[0] == "Closed loop: 60 worlds x 2 trials, seed 0 (dynabarn-like); Wilson 95 %."
    row = {
        (cells[1].strip(), cells[5].strip()): cells
        for cells in (line.split("|") for line in lines if "|" in line)
    }
    group = row[("`out/planners/paper-h0-t*`", "all")]
    assert [c.strip() for c in group[2:7]] == ["lfh-cp", "0", "0, 1, 2", "all", "24"]
    assert group[7].strip() == "25.0 % [10.0, 47.0]" and group[8].strip() == f"{1000 / 24:.1f} % [20.0, 60.0]"
    assert group[10].strip() == "20.0 ± 10.0 (10.0 / 20.0 / 30.0)" and group[11].strip() == "30.83 %"
    easy = row[("`out/planners/paper-h0-t*`", "easy")]
    assert easy[11].strip() == ""  # the paper's figure is over all 120 trials, not per tier
    alone = row[(f"`{dyna}`", "all")]  # one training seed: no group, no spread
    assert [c.strip() for c in alone[2:5]] == ["dyna-lflh", "0", "0"] and alone[11].strip() == "22.50 %"
    assert alone[10].strip() == "" and alone[7].strip() == "12.5 % [10.0, 47.0]"
    assert row[("oracle (privileged)", "all")][2].strip() == "baseline"
    assert ("straight", "all") in row
    assert not any("paper-h0-t0`" in line for line in lines)  # grouped members are not repeated

    cells = {
        line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
        for line in lines
        if "|" in line
    }
    assert cells["lfh-cp"] == ["0", "1,000", "40.00", "50.00", "lfh-cp", "62.21"]
    assert cells["dyna-lflh"] == ["0", "300", "8.00", "12.50", "dyna-lflh", "11.05"]
    assert "- coverage unfinished, left out: paper-h1" in lines
    # Table II's subsets: each method's two frames and the paper's column for that method
    assert cells["r, theta, s, psi"] == ["8.00", "12.50", "11.05", "40.00", "50.00", "62.21"]
    assert cells["r"] == ["90.00", "95.00", "89.47", "100.00", "100.00", "100.00"]


def test_the_subsets_table_gives_each_subsets_mean_and_sd_over_seeds():
    script = load_script()
    runs = [
        script.RunCoverage(
            "a", "lfh-cp", seed, subsets={"r": dcs}, authors_subsets={"r": 2 * dcs}, paper_subsets={"r": 9.0}
        )
        for seed, dcs in ((0, 10.0), (1, 20.0))
    ]
    head, rule, row = script.subsets_table(runs)
    assert "lfh-cp robot frame (seeds 0, 1)" in head and rule.count("---") == 4
    assert [c.strip() for c in row.split("|")[1:-1]] == ["r", "15.00 ± 7.07", "30.00 ± 14.14", "9.00"]


def test_the_spread_is_the_mean_and_sample_sd_then_each_value():
    spread = load_script()._spread
    assert spread([1.0, 2.0, 3.0]) == "2.00 ± 1.00 (1.00 / 2.00 / 3.00)"  # sd with n - 1
    assert spread([7.0]) == "7.00" and spread([]) == ""


FAKE_CLI = """#!/usr/bin/env bash
# records each command line; writes the records the next steps and the table read
echo "$*" >> "$LOG"
value() { local key=$1; shift; while [ $# -gt 0 ]; do [ "$1" = "$key" ] && { echo "$2"; return; }; shift; done; }
case $1 in
  generate)
    run=$(value --run "$@"); pipeline=$(value --pipeline "$@"); mkdir -p "$run"
    method=lfh-cp; [ "$pipeline" = dyna-lflh ] && method=dyna-lflh
    echo "{\\"config\\": {\\"hallucinate\\": {\\"method\\": \\"$method\\", \\"seed\\": 0}}}" > "$run/pipeline.json" ;;
  train-planner)
    out=$(value --out "$@"); mkdir -p "$out"
    echo "{\\"datasets\\": [{\\"url\\": \\"$(value --run "$@")/render\\"}]}" > "$out/config.json" ;;
  evaluate)
    out=$(value --out "$@"); mkdir -p "$out"
    echo '{"worlds": 60, "trials": 2, "seed": 0, "worlds_source": "dynabarn-like", "intervals": "Wilson", "planners": []}' > "$out/summary.json" ;;
esac
"""


def test_compare_sh_runs_both_pipelines_trains_each_per_seed_and_evaluates_all_at_once(tmp_path: Path):
    cli = tmp_path / "lfhcp-data"
    cli.write_text(FAKE_CLI)
    cli.chmod(0o755)
    log = tmp_path / "log"
    env = {**os.environ, "LFHCP_DATA": str(cli), "PYTHON": sys.executable, "LOG": str(log), "SEEDS": "0 1"}
    script = SCRIPT.parent / "compare.sh"
    done = subprocess.run(
        ["bash", str(script), "rec.p", "out", "--set", "hallucinate.phase2_epochs=5"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    commands = log.read_text().splitlines()
    generates = [c for c in commands if c.startswith("generate")]
    assert generates == [
        f"generate rec.p --run out/runs/{p}-h{s} --pipeline {p} --workers 2 --set hallucinate.seed={s} "
        "--set hallucinate.phase2_epochs=5"
        for s in (0, 1)
        for p in ("paper", "dyna-lflh")
    ]
    trainings = [c for c in commands if c.startswith("train-planner")]
    assert len(trainings) == 12 and trainings[0] == (
        "train-planner --run out/runs/paper-h0 --out out/planners/paper-h0-t0 --pipeline planner-cpu "
        "--set planner.seed=0"
    )
    (evaluate,) = [c for c in commands if c.startswith("evaluate")]
    planners = [
        f"out/planners/{p}-h{s}-t{t}" for s in (0, 1) for p in ("paper", "dyna-lflh") for t in (0, 1, 2)
    ]
    assert evaluate == (
        f"evaluate {' '.join(planners)} straight dwa oracle oracle-sensed --worlds dynabarn-like --trials 2 "
        "--workers 2 --out out/evaluation"
    )
    (coverage,) = [c for c in commands if c.startswith("coverage")]
    assert coverage == (
        "coverage out/runs/paper-h0/render --against out/runs/dyna-lflh-h0/render --workers 2 "
        "--report out/coverage.html"
    )
    table = (tmp_path / "out" / "table.md").read_text()
    assert table.startswith("Closed loop: 60 worlds x 2 trials") and "| method | h_psi seeds |" in table
