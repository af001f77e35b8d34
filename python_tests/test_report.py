"""examples/report.py end to end (subprocess).

`test_report_with_quadrs` runs the real bindings with a short duration, and nothing
may be skipped there. The tests below it run the script against a stand-in
`quadrs` package written here (numpy only), to check the skip notes for controllers
and functions a build does not have, and the argument checks.
"""

import json
import pathlib
import subprocess
import sys
import textwrap

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
SCRIPT = REPO / "examples" / "report.py"

LABELS = {
    "lqr": "| LQR (saturated) | 4.1 (LQR) |",
    "mpc_u": "| MPC, control constraints | 4.1 (MPC) |",
    "mpc_ux": "| MPC, control + state constraints | 4.2 |",
    "ndi": "| NDI | 5.1 |",
    "andi": "| ANDI (NDI + UKF wind) | 6.1 |",
}
REPORT_NUMBERS = ["6.59534", "4.5934", "1.84855", "2.797246", "0.41897", "0.60671", "0.29701"]
FIGS = ("tracking", "velocities", "trajectory_3d", "rpm", "solve_time")


def run_report(out, *extra, env=None, check=True):
    cmd = [sys.executable, str(SCRIPT), "--out", str(out), *extra]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    if check:
        assert p.returncode == 0, p.stderr
    return p


def check_tables(out):
    md = (out / "results.md").read_text()
    for key, row in LABELS.items():
        assert row in md, f"MSE table has no row for {key}"
    for number in REPORT_NUMBERS:
        assert number in md
    js = json.loads((out / "results.json").read_text())
    assert set(js["runs"]) == set(LABELS)
    return md, js


def check_figures(out, js):
    for key, run in js["runs"].items():
        if run["metrics"] is None:
            assert run["note"], f"{key} skipped without a note"
            continue
        assert len(run["metrics"]["mse"]) == 3
        for what in FIGS:
            png = out / f"{key}_{what}.png"
            assert png.stat().st_size > 1000, png
    if js["runs"]["andi"]["metrics"] is not None:
        assert (out / "andi_wind.png").stat().st_size > 1000


def test_report_with_quadrs(tmp_path):
    """With the real bindings nothing is skipped: every run has its metrics and figures,
    every controller its ultimate bound."""
    out = tmp_path / "rep"
    run_report(out, "--duration", "2", "--bound-duration", "6", "--bound-points", "2",
               "--horizon", "10", "--dpi", "40", "--envelope-starts", "1")
    md, js = check_tables(out)
    check_figures(out, js)
    assert "not comparable" in md  # 2 s runs
    assert "## Flight envelope" in md
    rows = js["envelope"]
    assert len(rows) == 8 and all("starts" in r for r in rows), rows
    for r in rows:
        assert r["starts"] == 9 and r["rate"] == 1.0, r  # 1 random start + 8 corners
        png = out / f"envelope_{r['controller']}_{r['reference']}.png"
        assert png.stat().st_size > 1000
    for key, run in js["runs"].items():
        assert run["metrics"] is not None, (key, run["note"])
    assert (out / "andi_wind.png").stat().st_size > 1000
    assert js["ultimate_bound"], "no ultimate-bound sweep"
    for ctrl, b in js["ultimate_bound"].items():
        assert b["result"] is not None, (ctrl, b["note"])
        assert len(b["result"]["sigma"]) == 2
        assert (out / f"ultimate_bound_{ctrl}.png").stat().st_size > 1000


# ------------------------------------------------------- stand-in bindings --

FAKE = textwrap.dedent(
    '''
    """Stand-in for quadrs: only LQR and ANDI exist, and no ultimate_bound."""
    import types
    import numpy as np

    __version__ = "0.0.0-stand-in"

    def available_controllers():
        return ["lqr", "andi"]

    def simulate(controller, duration=100.0, wind="sine", seed=0, control_rate=50.0, **options):
        if controller not in available_controllers():
            raise ValueError(f"unknown controller {controller!r}")
        n = int(round(duration * control_rate))
        t = np.arange(n) / control_rate
        ref = np.zeros((n, 12))
        ref[:, 0] = 20 * np.sin(2 * np.pi * t / 20)
        x = ref + 0.01
        wind_f = np.zeros((n, 3))
        wind_f[:, 0] = 5 * np.sin(2 * np.pi * t / 50)
        return types.SimpleNamespace(
            controller=controller, t=t, x=x, x_ref=ref, u=np.ones((n, 4)),
            rpm=np.full((n, 4), 187.0), wind=wind_f,
            wind_est=wind_f + 0.1 if controller == "andi" else None,
            compute_time=np.full(n, 1e-5), mse=np.full(3, 1e-4),
            saturated=np.zeros(n, bool),
        )
    '''
)


@pytest.fixture
def fake_env(tmp_path):
    pkg = tmp_path / "fake" / "quadrs"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(FAKE)
    import os

    env = dict(os.environ)
    env["PYTHONPATH"] = str(tmp_path / "fake")
    return env


def test_report_skips_what_the_build_lacks(tmp_path, fake_env):
    out = tmp_path / "rep"
    p = run_report(out, "--duration", "12", "--bound-duration", "6", "--bound-points", "2",
                   "--dpi", "40", env=fake_env)
    assert "2/5 runs" in p.stdout
    md, js = check_tables(out)
    check_figures(out, js)
    assert js["runs"]["lqr"]["metrics"]["mse"] == pytest.approx([1e-4] * 3)
    assert js["runs"]["ndi"]["metrics"] is None
    assert "controller 'ndi' is not available" in md
    assert "controller 'mpc' is not available" in md
    assert "quadrs.ultimate_bound is not in this build" in md
    assert "quadrs.envelope is not in this build" in md
    assert js["runs"]["andi"]["metrics"]["wind_est_rms"] == pytest.approx(0.1 * 3**0.5)
    assert not (out / "ndi_tracking.png").exists()
    assert "| LQR (saturated) | 4.1 (LQR) |" in p.stdout  # the MSE table is printed too


def test_report_no_bound(tmp_path, fake_env):
    out = tmp_path / "rep"
    run_report(out, "--duration", "1", "--no-bound", "--dpi", "30", env=fake_env)
    md, js = check_tables(out)
    assert "Skipped (`--no-bound`)" in md and js["ultimate_bound"] == {}


def test_report_bad_arguments(tmp_path, fake_env):
    for args, msg in (
        (["--duration", "-1"], "--duration must be > 0"),
        (["--duration", "nan"], "--duration must be > 0"),
        (["--bound-duration", "5"], "--bound-duration must be > 5"),
        (["--horizon", "0"], "--horizon must be >= 1"),
        (["--workers", "0"], "--workers must be >= 1"),
        (["--envelope-starts", "-1"], "--envelope-starts must be >= 0"),
    ):
        p = run_report(tmp_path / "bad", *args, env=fake_env, check=False)
        assert p.returncode != 0 and msg in p.stderr, (args, p.stderr)
