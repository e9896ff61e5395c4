"""The command line as a user runs it: subprocesses, exit codes, files."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper_scenario.toml"


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "tractor_fem.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def test_paper_prints_table3_within_2_percent_and_writes_figures(tmp_path):
    out = tmp_path / "figs"
    res = run("paper", "--out", str(out))
    assert res.returncode == 0, res.stderr
    rows = re.findall(r"^(\S+)\s+(\S+)\s+(\S+)\s+([\d.]+)%", res.stdout, flags=re.M)
    assert len(rows) >= 28
    for name, ours, paper, dev in rows:
        assert float(dev) <= 2.0, (name, ours, paper, dev)
    assert "exponentially stable" in res.stdout
    for name in ("fig2_modal_undamped", "fig3_physical_undamped", "fig4_modal_damped", "fig5_physical_damped"):
        p = out / f"{name}.png"
        assert p.stat().st_size > 10_000
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_example_config_writes_csv(tmp_path):
    res = run("run", str(EXAMPLE), "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    data = np.loadtxt(tmp_path / "paper_response.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "paper_response.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "x1", "x2"]
    assert data.shape == (50_001, len(header))
    np.testing.assert_allclose(data[0, 1:3], [0.05, 0.02])
    assert (tmp_path / "paper_response_physical.png").exists()


BAD = {
    "malformed.toml": ("[model\nm1 = 1", "toml"),
    "unknown.toml": ('[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\ncolour = 3\n', "scenario.colour"),
    "missing.toml": ('[model]\npreset = "paper"\n[scenario]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n', "scenario.t_span"),
    "type.toml": ('[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = "many"\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n', "scenario.n_elements"),
    "nan.toml": ('[model]\nm1 = nan\nm2 = 1.0\nk1 = 1.0\nk2 = 1.0\nb1 = 0.0\nb2 = 0.0\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n', "model.m1"),
    "inf.toml": ('[model]\npreset = "paper"\n[scenario]\nt_span = [0, inf]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n', "scenario.t_span"),
    "shape.toml": ('[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0, 0], velocity = [0, 0] }\n', "scenario.initial.displacement"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_config_exit_2_one_line(tmp_path, name):
    text, key = BAD[name]
    cfg = tmp_path / name
    cfg.write_text(text)
    res = run("run", str(cfg), "--out", str(tmp_path))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"error: {cfg}: {key}")
    assert "Traceback" not in res.stderr


def test_missing_config_and_unwritable_output(tmp_path):
    res = run("run", str(tmp_path / "nope.toml"))
    assert res.returncode == 2 and "does not exist" in res.stderr and "Traceback" not in res.stderr
    blocker = tmp_path / "file"
    blocker.write_text("x")
    res = run("run", str(EXAMPLE), "--out", str(blocker / "sub"))
    assert res.returncode == 2 and res.stderr.startswith("error:") and "Traceback" not in res.stderr


def test_huge_element_count_in_config_is_a_config_error(tmp_path):
    cfg = tmp_path / "huge.toml"
    cfg.write_text('[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 1000000000000\n'
                   'initial = { displacement = [0, 0], velocity = [0, 0] }\n')
    res = run("run", str(cfg), "--out", str(tmp_path))
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith(f"error: {cfg}: scenario.n_elements:")
    assert "Traceback" not in res.stderr
