"""The command line as a user runs it: subprocesses, exit codes, files."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

# The paper's model under the paper's Rayleigh decoupling: runs and sweeps warn (DecouplingWarning,
# checked in tests/test_response.py and tests/test_sweep.py), which is not what these check.
pytestmark = pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper_scenario.toml"


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tractor_fem.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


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


def test_run_writes_every_kth_node_of_output_every(tmp_path):
    text = EXAMPLE.read_text()
    full = tmp_path / "full"
    part = tmp_path / "part"
    assert run("run", str(EXAMPLE), "--out", str(full)).returncode == 0
    cfg = tmp_path / "every.toml"
    cfg.write_text(
        text.replace("[output]", "[output]\nevery = 100") if "[output]" in text else text + "\n[output]\nevery = 100\n"
    )
    res = run("run", str(cfg), "--out", str(part))
    assert res.returncode == 0, res.stderr
    a = np.loadtxt(full / "paper_response.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(part / "paper_response.csv", delimiter=",", skiprows=1)
    assert b.shape == (501, a.shape[1])
    np.testing.assert_array_equal(b, a[::100])


BAD = {
    "malformed.toml": ("[model\nm1 = 1", "toml"),
    "unknown.toml": (
        '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\ncolour = 3\n',
        "scenario.colour",
    ),
    "missing.toml": (
        '[model]\npreset = "paper"\n[scenario]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n',
        "scenario.t_span",
    ),
    "type.toml": (
        '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = "many"\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n',
        "scenario.n_elements",
    ),
    "nan.toml": (
        "[model]\nm1 = nan\nm2 = 1.0\nk1 = 1.0\nk2 = 1.0\nb1 = 0.0\nb2 = 0.0\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n",
        "model.m1",
    ),
    "inf.toml": (
        '[model]\npreset = "paper"\n[scenario]\nt_span = [0, inf]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n',
        "scenario.t_span",
    ),
    "every.toml": (
        '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n[output]\nevery = 0\n',
        "output.every",
    ),
    # the file names made from it (its staging folder first) would pass the 255 bytes of a name:
    # it named the output folder ("o: cannot write into the folder (File name too long)")
    "stem.toml": (
        '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n[output]\nstem = "'
        + "a" * 300
        + '"\n',
        "output.stem: 300 bytes long",
    ),
    "shape.toml": (
        '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0, 0], velocity = [0, 0] }\n',
        "scenario.initial.displacement",
    ),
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
    cfg.write_text(
        '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 1000000000000\n'
        "initial = { displacement = [0, 0], velocity = [0, 0] }\n"
    )
    res = run("run", str(cfg), "--out", str(tmp_path))
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith(f"error: {cfg}: scenario.n_elements:")
    assert "Traceback" not in res.stderr


# ----------------------------------------------------------------------------- outputs

SMALL_RUN = (
    '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 200\n'
    'initial = { displacement = [0.05, 0.02], velocity = [0, 0] }\n[output]\nstem = "small"\n'
)
SMALL_SWEEP = (
    '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 2]\nn_elements = 400\n'
    "initial = { displacement = [0.05, 0.02], velocity = [0, 0] }\n"
    '[sweep]\nk1 = [6000.0, 7500.0]\nmetrics = ["peak_x", "rms_a"]\n[output]\nstem = "sw"\nplots = ["rms_a_1"]\n'
)


def test_a_sweep_warns_once_of_its_base_models_decoupling(tmp_path):
    # the paper's model under the default Rayleigh decoupling: the estimate's timed first chunk
    # and the sweep both warned, so the line came twice
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(SMALL_SWEEP)
    res = run("sweep", str(cfg), "--out", str(tmp_path / "o"), "--no-progress")
    assert res.returncode == 0, res.stderr
    assert res.stderr.count("warning: DecouplingWarning:") == 1 and "the base model" in res.stderr, res.stderr


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_existing_outputs_are_refused_without_force_for_every_command(tmp_path):
    run_cfg, sweep_cfg = tmp_path / "run.toml", tmp_path / "sweep.toml"
    run_cfg.write_text(SMALL_RUN)
    sweep_cfg.write_text(SMALL_SWEEP)
    for command, cfg, first in (("run", run_cfg, "small.csv"), ("sweep", sweep_cfg, "sw.csv")):
        out = tmp_path / command
        res = (
            run(command, str(cfg), "--out", str(out), "--no-progress")
            if command == "sweep"
            else run(command, str(cfg), "--out", str(out))
        )
        assert res.returncode == 0, res.stderr
        before = (out / first).read_bytes()
        (out / first).write_text("keep me")
        again = run(command, str(cfg), "--out", str(out))
        assert again.returncode == 2 and again.stderr == f"error: {out / first}: exists; pass --force to replace it\n", (
            again.stderr
        )
        assert (out / first).read_text() == "keep me" and again.stdout == ""
        forced = run(command, str(cfg), "--out", str(out), "--force")
        assert forced.returncode == 0, forced.stderr
        assert (out / first).read_bytes() == before  # deterministic output, replaced
        assert _hidden(out) == []
    out = tmp_path / "paper"
    out.mkdir()
    (out / "fig4_modal_damped.png").write_text("keep me")
    res = run("paper", "--out", str(out))
    assert res.returncode == 2 and "fig4_modal_damped.png: exists; pass --force" in res.stderr and res.stdout == ""
    assert "--force" in run("run", "--help").stdout and "--force" in run("paper", "--help").stdout


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_output_files_follow_the_umask(tmp_path, mask):
    cfg = tmp_path / "run.toml"
    cfg.write_text(SMALL_RUN)
    res = subprocess.run(
        [sys.executable, "-m", "tractor_fem.cli", "run", str(cfg), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=300,
        umask=mask,
    )
    assert res.returncode == 0, res.stderr
    for name in ("small.csv", "small_modal.png", "small_physical.png"):
        assert (tmp_path / "o" / name).stat().st_mode & 0o777 == 0o666 & ~mask, name


def test_sweep_plot_of_a_column_not_computed_is_refused_before_running(tmp_path):
    for plots, col in (('["peak_q_1"]', "peak_q_1"), ('["settling_time_1"]', "settling_time_1"), ('["rms_a_3"]', "rms_a_3")):
        cfg = tmp_path / "p.toml"
        cfg.write_text(SMALL_SWEEP.replace('plots = ["rms_a_1"]', f"plots = {plots}"))
        res = run("sweep", str(cfg), "--out", str(tmp_path / "o"), "--no-progress")
        assert res.returncode == 2, res.stderr
        assert res.stderr.startswith(f"error: {cfg}: output.plots[0]: '{col}' is not a metric column of this sweep")
        assert not (tmp_path / "o").exists()


def test_a_failed_write_leaves_the_previous_outputs(tmp_path, monkeypatch, capsys):
    from tractor_fem import cli
    from tractor_fem.sweep import SweepResult

    cfg = tmp_path / "sweep.toml"
    cfg.write_text(SMALL_SWEEP)
    out = tmp_path / "o"
    assert cli.main(["sweep", str(cfg), "--out", str(out), "--no-progress"]) == 0
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(old) == ["sw.csv", "sw.parquet", "sw_rms_a_1.png"]

    def broken(self, path):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(SweepResult, "to_parquet", broken)
    cfg.write_text(SMALL_SWEEP.replace("k1 = [6000.0, 7500.0]", "k1 = [6500.0, 8000.0]"))
    assert cli.main(["sweep", str(cfg), "--out", str(out), "--no-progress", "--force"]) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old  # the CSV written first did not replace the old one


def test_ctrl_c_writes_a_partial_table_under_its_own_name(tmp_path, monkeypatch, capsys):
    import dataclasses
    import sys as _sys

    import pandas as pd
    from tractor_fem import cli

    package = _sys.modules["tractor_fem.sweep"]
    real = package.sweep

    def interrupted(*args, **kwargs):
        res = real(*args, **kwargs)
        part = dataclasses.replace(res, table=res.table.iloc[:1], status="interrupted")
        raise package.SweepInterrupted(part)

    cfg = tmp_path / "sweep.toml"
    cfg.write_text(SMALL_SWEEP)
    out = tmp_path / "o"
    assert cli.main(["sweep", str(cfg), "--out", str(out), "--no-progress"]) == 0
    complete = (out / "sw.csv").read_bytes()
    monkeypatch.setattr(package, "sweep", interrupted)
    assert cli.main(["sweep", str(cfg), "--out", str(out), "--no-progress", "--force"]) == 130
    captured = capsys.readouterr()
    printed = captured.out
    assert "interrupted: 1 of 2 cases" in printed and "sw.partial.csv" in printed
    assert captured.err == "error: interrupted\n"  # one line, as the command's Ctrl-C anywhere else
    assert (out / "sw.csv").read_bytes() == complete  # the complete table is not replaced
    part = pd.read_parquet(out / "sw.partial.parquet")
    assert len(part) == 1 and list(part.index) == [0]
    assert sorted(p.name for p in out.iterdir()) == [
        "sw.csv",
        "sw.parquet",
        "sw.partial.csv",
        "sw.partial.parquet",
        "sw_rms_a_1.png",
    ]


STREAM_SWEEP = SMALL_SWEEP.replace("k1 = [6000.0, 7500.0]", "k1 = [6000.0, 7500.0, 9000.0]\nb1 = [10.0, 30.0]")


def test_sweep_streams_past_the_memory_budget_with_the_same_files(tmp_path, capsys):
    import pandas as pd
    from tractor_fem import cli

    cfg = tmp_path / "sweep.toml"
    cfg.write_text(STREAM_SWEEP)
    outputs = {}
    for name, flags in (("held", []), ("budget", ["--memory-budget", "0.001"]), ("flag", ["--stream"])):
        assert cli.main(["sweep", str(cfg), "--out", str(tmp_path / name), "--no-progress", *flags]) == 0
        printed = capsys.readouterr().out
        estimate = printed.splitlines()[0]
        assert estimate.startswith("estimate: 6 cases, 8 columns: table ") and "cases timed" in estimate, printed
        assert estimate.endswith("streaming the rows to the files" if flags else "table held in memory"), estimate
        assert ("streamed in 1 row groups" in printed) == bool(flags), printed
        outputs[name] = {p.name: p for p in (tmp_path / name).iterdir()}
    for name in ("budget", "flag"):
        assert sorted(outputs[name]) == ["sw.csv", "sw.parquet", "sw_rms_a_1.png"]
        assert outputs[name]["sw.csv"].read_bytes() == outputs["held"]["sw.csv"].read_bytes()
        pd.testing.assert_frame_equal(
            pd.read_parquet(outputs[name]["sw.parquet"]), pd.read_parquet(outputs["held"]["sw.parquet"]), check_exact=True
        )
    res = run("sweep", str(cfg), "--out", str(tmp_path / "x"), "--memory-budget", "-1")
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "--memory-budget" in res.stderr, res.stderr


def test_ctrl_c_while_streaming_writes_the_partial_files(tmp_path, monkeypatch, capsys):
    import sys as _sys

    import pandas as pd
    from tractor_fem import cli

    package = _sys.modules["tractor_fem.sweep"]
    real = package.stream_sweep

    def stop_at_9000(r):
        if r.modal.model.stiffness[1, 1] == 9000.0:
            raise KeyboardInterrupt
        return 0.0

    def interrupted(grid, to, **kwargs):
        return real(grid, to, **{**kwargs, "metrics": [*kwargs["metrics"], stop_at_9000]})

    cfg = tmp_path / "sweep.toml"
    cfg.write_text(STREAM_SWEEP)
    out = tmp_path / "o"
    monkeypatch.setattr(package, "stream_sweep", interrupted)
    assert cli.main(["sweep", str(cfg), "--out", str(out), "--no-progress", "--stream"]) == 130
    captured = capsys.readouterr()
    printed = captured.out
    assert "interrupted: " in printed and "sw.partial.parquet" in printed, printed
    assert captured.err == "error: interrupted\n", captured.err
    assert sorted(p.name for p in out.iterdir()) == ["sw.partial.csv", "sw.partial.parquet"]  # no plot, no temporary files
    part = pd.read_parquet(out / "sw.partial.parquet")
    assert {0, 1, 2, 3} <= set(part.index) and 4 not in part.index  # cases 4, 5 have k1 = 9000
    back = pd.read_csv(out / "sw.partial.csv", index_col="case", keep_default_na=False, na_values=["NaN"])
    pd.testing.assert_frame_equal(back, part, check_exact=True)


def test_sigterm_removes_the_temporary_files(tmp_path):
    import os
    import signal
    import time

    cfg = tmp_path / "long.toml"
    cfg.write_text(SMALL_SWEEP.replace("k1 = [6000.0, 7500.0]", "k1 = [" + ", ".join(str(5000.0 + i) for i in range(4000)) + "]"))
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tractor_fem.cli", "sweep", str(cfg), "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (out.exists() and _hidden(out)):
        time.sleep(0.05)
    assert _hidden(out), "the run never staged its outputs"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert not os.path.lexists(out)  # the run made the folder and left it empty: removed


# ----------------------------------------------------------------------------- ride reports, interrupts

SMALL_RIDE = (
    '[model]\npreset = "paper"\n[road]\nclass = "D"\nseed = 1\nspeed = 3.0\n'
    "[ride]\nduration = 4.0\nwarmup = 1.0\nchunk_seconds = 5.0\n"
)
RIDE_FILES = sorted(
    [
        *("report.md", "metrics.csv", "running_rms.csv", "weighted_spectrum.csv"),
        *("road_psd.png", "transmissibility.png", "weighted_spectrum.png", "running_rms.png"),
    ]
)


def test_ride_replaces_only_its_own_files(tmp_path):
    cfg = tmp_path / "day.toml"
    cfg.write_text(SMALL_RIDE)
    mine = tmp_path / "mydata"
    (mine / "sub").mkdir(parents=True)
    (mine / "thesis.txt").write_text("precious")
    (mine / "metrics.csv").write_text("old")
    res = run("ride", str(cfg), "--out", str(mine))
    assert res.returncode == 2 and res.stderr == f"error: {mine / 'metrics.csv'}: exists; pass --force to replace it\n"
    for _ in range(2):  # into a folder with other files, then over its own report
        res = run("ride", str(cfg), "--out", str(mine), "--force")
        assert res.returncode == 0, res.stderr
        assert sorted(p.name for p in mine.iterdir()) == sorted([*RIDE_FILES, "sub", "thesis.txt"])
        assert (mine / "thesis.txt").read_text() == "precious" and (mine / "sub").is_dir()
        assert (mine / "metrics.csv").read_text().startswith("quantity,value,unit")
    # the current folder: the same, and nothing hidden left beside or inside it
    res = run("ride", str(cfg), "--out", ".", "--force", cwd=mine)
    assert res.returncode == 0 and res.stderr == "" and res.stdout.startswith(".: A(8) = "), res.stderr
    assert sorted(p.name for p in mine.iterdir()) == sorted([*RIDE_FILES, "sub", "thesis.txt"])
    assert _hidden(tmp_path) == [] and (mine / "thesis.txt").read_text() == "precious"


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_ride_report_folder_follows_the_umask(tmp_path, mask):
    cfg = tmp_path / "day.toml"
    cfg.write_text(SMALL_RIDE)
    out = tmp_path / "new" / "report"
    res = subprocess.run(
        [sys.executable, "-m", "tractor_fem.cli", "ride", str(cfg), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        umask=mask,
    )
    assert res.returncode == 0, res.stderr
    for folder in (out, out.parent):
        assert folder.stat().st_mode & 0o777 == 0o777 & ~mask, folder
    for name in RIDE_FILES:
        assert (out / name).stat().st_mode & 0o777 == 0o666 & ~mask, name


def test_output_location_is_checked_before_computing(tmp_path, monkeypatch, capsys):
    from tractor_fem import cli, ride_report

    def never(*args, **kwargs):
        raise AssertionError("computed before the output folder was checked")

    monkeypatch.setattr(ride_report, "ride_day", never)
    cfg = tmp_path / "day.toml"
    cfg.write_text(SMALL_RIDE)
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert cli.main(["ride", str(cfg), "--out", str(afile / "sub")]) == 2
    assert capsys.readouterr().err == f"error: {afile / 'sub'}: cannot be the output folder: {afile} is not a folder\n"
    assert cli.main(["ride", str(cfg), "--out", str(afile)]) == 2
    assert capsys.readouterr().err == f"error: {afile}: cannot be the output folder: {afile} is not a folder\n"
    # a folder that cannot be made is named as given, not by a temporary name
    assert cli.main(["ride", str(cfg), "--out", "/proc/x"]) == 2
    assert capsys.readouterr().err == "error: /proc/x: cannot create the folder (No such file or directory)\n"
    run_cfg = tmp_path / "run.toml"
    run_cfg.write_text(SMALL_RUN)
    monkeypatch.setattr("tractor_fem.response.forced_response", never)
    assert cli.main(["run", str(run_cfg), "--out", str(afile / "sub")]) == 2
    assert capsys.readouterr().err == f"error: {afile / 'sub'}: cannot be the output folder: {afile} is not a folder\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "day.toml", "run.toml"]


INTERRUPT = """
import sys
import tractor_fem.{module} as m
def interrupted(*args, **kwargs):
    raise KeyboardInterrupt
m.{function} = interrupted
from tractor_fem.cli import main
raise SystemExit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize(
    ("command", "module", "function"),
    [("run", "response", "forced_response"), ("run", "plots", "plot_physical"), ("ride", "ride_report", "ride_day")],
)
def test_ctrl_c_is_one_line_exit_130_and_leaves_no_folder(tmp_path, command, module, function):
    cfg = tmp_path / "c.toml"
    # the exact equations: no DecouplingWarning before the interrupt, stderr is the one line
    exact_run = SMALL_RUN.replace("n_elements = 200\n", 'n_elements = 200\ndecoupling = "coupled"\n')
    cfg.write_text(exact_run if command == "run" else SMALL_RIDE)
    out = tmp_path / "new" / "o"
    res = subprocess.run(
        [sys.executable, "-c", INTERRUPT.format(module=module, function=function), command, str(cfg), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 130 and res.stderr == "error: interrupted\n", res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]  # the folders it made are gone


# ----------------------------------------------------------------------------- configs that crash a parser

BASE_RUN = '[model]\npreset = "paper"\n[scenario]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n'
HOSTILE = {
    "digits400": (BASE_RUN + "t_span = [0, 1" + "0" * 400 + "]\n", "scenario.t_span[1]: must be finite"),
    "digits5000": (BASE_RUN + "t_span = [0, 1" + "0" * 5000 + "]\n", "toml: "),
    "nested5000": (BASE_RUN + "t_span = " + "[" * 5000 + "]" * 5000 + "\n", "toml: arrays or tables nested too deeply"),
    "nested20": (BASE_RUN + "t_span = " + "[" * 20 + "]" * 20 + "\n", "scenario.t_span"),
    "model400": (
        "[model]\nm1 = 1"
        + "0" * 400
        + "\nm2 = 1.0\nk1 = 1.0\nk2 = 1.0\nb1 = 0.0\nb2 = 0.0\n"
        + BASE_RUN.split("\n", 2)[2]
        + "t_span = [0, 1]\n",
        "model.m1: must be finite",
    ),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_configs_exit_2_with_one_keyed_line(tmp_path, name):
    text, key = HOSTILE[name]
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(text)
    res = run("run", str(cfg), "--out", str(tmp_path / "o"))
    assert res.returncode == 2, res.stderr
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {cfg}: {key}"), res.stderr
    assert re.match(rf"error: {re.escape(str(cfg))}: [\w.\[\]]+: \S", lines[0]), lines[0]


def test_endless_and_huge_files_are_refused_unread(tmp_path):
    big = tmp_path / "big.toml"
    big.write_bytes(b"# " + b"x" * (9 * 2**20) + b"\n")
    for path in ("/dev/zero", str(big)):
        res = run("run", path, "--out", str(tmp_path / "o"))
        assert res.returncode == 2 and res.stderr == f"error: {path}: file: larger than 8 MiB; not a configuration file\n", (
            res.stderr
        )


def test_a_numerical_failure_exits_1_with_one_line_and_no_folder(tmp_path, capsys):
    # An undamped model's ride has an unbounded class estimate: SingularSystemError, which is a
    # LinAlgError and so a ValueError; it was caught as a bad file (exit 2). The documented status
    # of a numerical failure is 1.
    from tractor_fem import cli

    cfg = tmp_path / "undamped.toml"
    cfg.write_text(
        '[model]\nmass = [[100.0]]\nstiffness = [[10000.0]]\ndamping = [[0.0]]\n[road]\nclass = "D"\nspeed = 3.0\n'
        "length = 200.0\n[ride]\nduration = 10.0\nwarmup = 0.0\n"
    )
    out = tmp_path / "report"
    assert cli.main(["ride", str(cfg), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: frequencies: K - w^2 M + i w B is singular at f = 1.59155 Hz") and err.count("\n") == 1
    assert not out.exists()


def test_ride_reports_a_road_measured_at_uneven_spacing(tmp_path):
    # The road figure's Welch PSD refused a profile sampled at uneven spacing, after the day was
    # solved, with an error that named neither the file nor the key.
    rng = np.random.default_rng(2)
    s = np.concatenate([[0.0], np.cumsum(rng.uniform(0.04, 0.06, 1200))])
    np.savetxt(tmp_path / "uneven.csv", np.column_stack([s, 0.01 * np.sin(s)]), delimiter=",")
    cfg = tmp_path / "day.toml"
    cfg.write_text(
        '[model]\npreset = "paper"\n[road]\nprofile = "uneven.csv"\nspeed = 3.0\n[ride]\nduration = 4.0\nwarmup = 1.0\n'
    )
    res = run("ride", str(cfg), "--out", str(tmp_path / "out"))
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == RIDE_FILES


@pytest.mark.parametrize(
    "rows", [np.column_stack([np.linspace(0.0, 100.0, 1001), np.zeros(1001)]), np.array([[0.0, 0.0], [100.0, 0.5]])]
)
def test_ride_reports_a_level_profile_and_one_of_two_samples(tmp_path, rows):
    # A level test track stopped with "zero-size array to reduction operation minimum" (its PSD
    # is 0 on log axes), and two samples with an IndexError traceback (no PSD at all).
    np.savetxt(tmp_path / "track.csv", rows, delimiter=",")
    cfg = tmp_path / "day.toml"
    cfg.write_text(
        '[model]\npreset = "paper"\n[road]\nprofile = "track.csv"\nspeed = 3.0\n[ride]\nduration = 4.0\nwarmup = 1.0\n'
    )
    res = run("ride", str(cfg), "--out", str(tmp_path / "out"))
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == RIDE_FILES
    shown = [line for line in res.stderr.splitlines() if "CoarseProfileWarning" not in line]
    assert shown == [], res.stderr  # no plotting or SciPy warnings either


def test_ride_names_a_bad_cell_of_its_profile_by_the_files_line(tmp_path, capsys):
    # `tractor-fem ride` gave the reader's own wording ("path: ...", numpy's data row counted from
    # 0 after the header); `run` gives the file's line, and so does `ride` now.
    from tractor_fem import cli

    (tmp_path / "bad.csv").write_text("distance,height\n0,0\n1,c\n2,0\n")
    cfg = tmp_path / "day.toml"
    cfg.write_text('[model]\npreset = "paper"\n[road]\nprofile = "bad.csv"\nspeed = 3.0\n[ride]\nduration = 4.0\nwarmup = 1.0\n')
    assert cli.main(["ride", str(cfg), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == (
        f"error: {cfg}: road.profile: {tmp_path / 'bad.csv'}: not a table of numbers (line 3, column 2: 'c' is not a number)\n"
    )
    assert not (tmp_path / "out").exists()


def test_ride_names_the_profile_whose_ground_load_is_beyond_float64(tmp_path, capsys):
    # finite heights of 1e308 m whose load G_k z is not: the solve's "error: ground: ..." named
    # neither the file nor its key
    from tractor_fem import cli

    s = np.linspace(0.0, 40.0, 4001)
    np.savetxt(tmp_path / "huge.csv", np.column_stack([s, np.full_like(s, 1e308)]), delimiter=",")
    cfg = tmp_path / "day.toml"
    cfg.write_text('[model]\npreset = "paper"\n[road]\nprofile = "huge.csv"\nspeed = 3.0\n[ride]\nduration = 4.0\nwarmup = 1.0\n')
    assert cli.main(["ride", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {cfg}: road.profile: ground: the ground load") and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()
