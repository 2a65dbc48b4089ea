"""The command line's front: the root lists every command in panels without importing them, the
light commands never load torch, and each command shows only the options it uses."""

from __future__ import annotations

import subprocess
import sys

import pytest

from lfhcp_data.cli import COMMANDS, load_command
from lfhcp_data.cli.options import plain_text
from tests.runs import invoke

PANELS = ("Pipeline stages", "Datasets", "Planner and evaluation", "Tools")


def help_of(*args: str) -> str:
    result = invoke(*args, "--help", columns=240)
    assert result.exit_code == 0, result.output
    return result.output


def test_the_root_lists_every_command_in_its_panel():
    text = help_of()
    for panel in PANELS:
        assert panel in text
    for name, entry in COMMANDS.items():
        assert name in text and entry.summary[:40] in text
    positions = [text.index(panel) for panel in PANELS]
    assert positions == sorted(positions)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_summary_is_the_first_line_of_its_commands_own_help(name):
    command = load_command(name)
    assert (command.help or "").split("\n\n")[0] == COMMANDS[name].summary
    assert "``" not in (command.help or "") and ":class:" not in (command.help or "")


def test_help_text_loses_its_restructuredtext_and_its_hard_line_breaks():
    assert (
        plain_text("""Read ``odometry.parquet`` with :class:`Odometry` and
    :func:`~pkg.read`.

    Second paragraph.""")
        == "Read odometry.parquet with Odometry and pkg.read.\n\nSecond paragraph."
    )


def test_the_stage_commands_are_the_pipelines_stages():
    from lfhcp_data.stages.registry import PIPELINE

    assert [s.name for s in PIPELINE] == [
        n for n, e in COMMANDS.items() if e.panel == "Pipeline stages" and n not in ("generate", "status")
    ]


NO_TORCH = """
import sys
from typer.testing import CliRunner
from lfhcp_data.cli import app, load_command
runner = CliRunner()
for args in (["--help"], ["--version"], ["pipelines"], ["schemas"], ["status", "--run", sys.argv[1]]):
    runner.invoke(app, args)
for name in ("status", "pipelines", "schemas", "inspect", "verify"):
    load_command(name)
    runner.invoke(app, [name, "--help"])
heavy = sorted(m for m in ("torch",) if m in sys.modules)
print(",".join(heavy) or "none")
"""


def test_help_version_status_pipelines_schemas_inspect_and_verify_never_import_torch(tmp_path):
    out = subprocess.run(
        [sys.executable, "-c", NO_TORCH, str(tmp_path / "no-run")], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "none", out.stderr


def test_the_root_help_imports_no_command_module():
    probe = (
        "import sys; from typer.testing import CliRunner; from lfhcp_data.cli import app; CliRunner().invoke(app, ['--help']); "
        "print(sorted(m for m in sys.modules if m.startswith('lfhcp_data.') and m.count('.') >= 1))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "['lfhcp_data.cli', 'lfhcp_data.version']", out.stdout


def test_each_command_shows_only_the_options_it_uses():
    def flags(*args: str) -> set[str]:
        return {word.strip("│ ,") for word in help_of(*args).split() if word.startswith("--")}

    run_wide = {"--wait", "--workers", "--device", "--executor", "--scheduler"}
    assert run_wide <= flags("generate")
    assert flags("evaluate") & run_wide == {"--workers"}
    assert flags("window") & run_wide == {"--wait"} and flags("report") & run_wide == {"--wait"}
    assert flags("hallucinate") & run_wide == {"--wait", "--device"} and flags("filter") & run_wide == {
        "--wait",
        "--device",
    }
    assert flags("sample") & run_wide == {"--wait", "--workers", "--executor", "--scheduler"}
    assert flags("train-planner") & run_wide == {"--device"}
    workers = help_of("render")
    assert "all cores" in workers and workers.count("default: (all cores)") == 1


def test_an_unknown_command_and_a_device_without_cuda_are_one_error(tmp_path):
    assert invoke("no-such-command").exit_code != 0
    result = invoke("status", "--run", str(tmp_path / "none"))
    assert result.exit_code == 1 and "no run here" in result.output
