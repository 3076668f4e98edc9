"""Every registered ``subsea-imu`` command has a working ``--help`` that shows a usage example, and
building the parser (what ``--help`` does) never loads matplotlib, rclpy or the plotting code."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import REPO

from subsea_imu_ros.cli import COMMANDS, main


def test_commands_are_registered():
    assert "import" in COMMANDS and "report" in COMMANDS


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_command_help_exits_0_and_shows_an_example_of_itself(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: subsea-imu {name}")
    example = out.split("example:", 1)
    assert len(example) == 2, f"{name} --help shows no example"
    assert f"subsea-imu {name} " in example[1], f"{name}'s example does not run {name}"


def test_top_level_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        assert name in out


def test_building_the_cli_loads_no_matplotlib_or_rclpy():
    code = (
        "import sys; from subsea_imu_ros.cli import build_parser; build_parser(); "
        "bad = [m for m in ('matplotlib', 'rclpy', 'subsea_imu_ros.report.launch') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
