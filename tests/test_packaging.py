"""The version has one source, the installed distribution's metadata, and every entry point reports it."""

from __future__ import annotations

import shutil
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import tractor_fem as tf


def _run(*cmd: str) -> str:
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=True)
    return done.stdout.strip()


def test_version_attribute_is_the_metadata_version() -> None:
    assert tf.__version__ == version("tractor_fem")
    assert tf.__version__ != "0+unknown"


def test_python_m_reports_the_metadata_version() -> None:
    assert _run(sys.executable, "-m", "tractor_fem", "--version") == f"tractor-fem {version('tractor_fem')}"


def test_console_script_reports_the_metadata_version() -> None:
    # The script installed beside this interpreter (a virtual environment's bin/), else the one on PATH.
    local = Path(sys.executable).parent / "tractor-fem"
    script = str(local) if local.exists() else shutil.which("tractor-fem")
    assert script is not None, "the tractor-fem console script is not installed"
    assert _run(script, "--version") == f"tractor-fem {version('tractor_fem')}"


def test_python_m_without_a_command_is_a_usage_error() -> None:
    done = subprocess.run([sys.executable, "-m", "tractor_fem"], check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith("error:") and "command" in done.stderr
