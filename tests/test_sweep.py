"""Parameter studies on Dask: distributed equals serial, resume, parsing, error rows.

One 2-worker LocalCluster (loopback, spawned processes, no dashboard) serves the whole
module. The distributed-equals-serial check runs the real contact experiment for 0.3 s
(lead-in shortened so the task window, and so every measure, is non-empty); the other
studies use ``fake_runner``, an instant test-only experiment that workers import by its
"module:function" path (spawned workers inherit this process's sys.path).
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import numpy as np
import pytest
from _scripts import run_script

from ns_drake.config import ScenarioError
from ns_drake.studies import cli, runner, sweep
from ns_drake.studies.params import SweepError, parse_param, surface_jitter
from ns_drake.studies.results import read_results
from ns_drake.studies.sweep import Study, plan, run_study
from ns_drake.studies.trials import run_trial

ROOT = Path(__file__).resolve().parent.parent
FAIL_AT_D = 5.0


def fake_runner(experiment: str, scenario) -> dict:
    """Instant and deterministic in the scenario; raises for controller.d >= FAIL_AT_D."""
    c = scenario.controller
    if c.d >= FAIL_AT_D:
        raise RuntimeError(f"injected failure at controller.d={c.d}")
    value = 10.0 * c.d + c.T + 0.01 * scenario.seed + scenario.environment.surface_offset_m
    return {"force_error_mean_n": value, "wall_time_s": 0.0, "status": "ok"}


FAKE = f"{__name__}:fake_runner"


@pytest.fixture(scope="module")
def client():
    with runner.open_client(workers=2) as c:
        yield c


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


# ---------------------------------------------------------------------------------------
# The real experiment, distributed and serial.

CONTACT = Study(
    experiment="contact",
    params=(parse_param("controller.d=1.0,1.4"),),
    trials=2,
    surface_jitter_m=0.0005,
    duration_s=0.3,
    sets=("task.lead_in_s=0.1",),
)


@pytest.fixture(scope="module")
def contact_run(client, tmp_path_factory):
    out = tmp_path_factory.mktemp("contact")
    return out, run_study(
        CONTACT, out, client=client, progress=False, measure=sweep.DEFAULT_MEASURE
    )


def test_the_cluster_is_two_local_processes_on_loopback(client):
    pids = client.run(os.getpid)
    assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()
    assert all(address.startswith("tcp://127.0.0.1:") for address in pids)
    assert client.scheduler.address.startswith("tcp://127.0.0.1:")
    assert {w["nthreads"] for w in client.scheduler_info()["workers"].values()} == {1}


def test_distributed_results_equal_serial_runs(contact_run):
    out, result = contact_run
    assert (result.executed, result.skipped, result.errors) == (4, 0, 0)
    rows = {r["trial_id"]: r for r in read_results(out / "results.csv")}
    assert len(rows) == 4
    for trial in plan(CONTACT):
        serial = run_trial(trial)  # In this process, not on the cluster.
        row = rows[trial.trial_id]
        assert row["controller.d"] == dict(trial.params)["controller.d"]
        assert row["seed"] == trial.seed and row["surface_offset_m"] == trial.surface_offset_m
        for key, value in serial.items():
            if key != "wall_time_s":
                assert _same(row[key], value), (key, row[key], value)
        assert math.isfinite(row["force_error_mean_n"]) and row["status"] == "ok"
    # The seed matters: it draws the sensor noise and the surface offset.
    by_seed = {r["seed"]: r["force_error_mean_n"] for r in rows.values()}
    assert by_seed[0] != by_seed[1]
    assert result.figure is not None and result.figure.stat().st_size > 0


def test_rerun_of_the_same_study_executes_nothing(contact_run):
    out, first = contact_run
    before = (out / "results.csv").read_bytes()
    # Nothing listens on port 1: connecting to it would fail, so this also shows that a
    # finished study starts no cluster and connects to none.
    again = run_study(CONTACT, out, scheduler="tcp://127.0.0.1:1", progress=False)
    assert (again.executed, again.skipped) == (0, 4)
    assert (out / "results.csv").read_bytes() == before
    assert all(_same(a[k], b[k]) for a, b in zip(again.rows, first.rows, strict=True) for k in a)


# ---------------------------------------------------------------------------------------
# Error rows and resume with the instant runner.


def test_a_trial_that_raises_in_its_worker_is_an_error_row(client, tmp_path):
    study = Study(
        params=(
            parse_param(f"controller.d=1.0,{FAIL_AT_D}"),
            parse_param("controller.T=0.1:0.2:2"),
        ),
        trials=2,
        runner=FAKE,
    )
    result = run_study(study, tmp_path, client=client, progress=False, measure="force_error_mean_n")
    assert (result.executed, result.errors) == (8, 4)
    for trial, row in zip(result.trials, result.rows, strict=True):
        d = dict(trial.params)["controller.d"]
        if d >= FAIL_AT_D:
            assert row["status"] == f"error: RuntimeError: injected failure at controller.d={d}"
            assert row["force_error_mean_n"] is None
        else:
            assert row["status"] == "ok"
            assert (
                row["force_error_mean_n"]
                == 10.0 + dict(trial.params)["controller.T"] + 0.01 * trial.seed
            )
    with (tmp_path / "summary_force_error_mean_n.csv").open(newline="") as f:
        summary = list(csv.DictReader(f))
    assert list(summary[0]) == [*study.keys, "trials", "n", "mean", "std", "min", "max"]
    ok = [float(r["mean"]) for r in summary if r["n"] == "2"]
    assert ok == pytest.approx([10.105, 10.205]) and [r["trials"] for r in summary] == ["2"] * 4
    assert [r["mean"] for r in summary if r["n"] == "0"] == ["nan", "nan"]
    assert result.figure == tmp_path / "force_error_mean_n.png" and result.figure.exists()

    # Errors are finished trials on a plain re-run; --retry-errors runs just them again.
    assert run_study(study, tmp_path, client=client, progress=False).executed == 0
    retried = run_study(study, tmp_path, client=client, progress=False, retry_errors=True)
    assert (retried.executed, retried.errors) == (4, 4)
    assert len(read_results(tmp_path / "results.csv")) == 8


def test_more_trials_run_only_the_new_seeds(client, tmp_path):
    one = Study(params=(parse_param("controller.d=0.8,1.2,1.6"),), trials=1, runner=FAKE)
    assert run_study(one, tmp_path, client=client, progress=False).executed == 3
    three = Study(params=one.params, trials=3, runner=FAKE)
    result = run_study(three, tmp_path, client=client, progress=False)
    assert (result.executed, result.skipped) == (6, 3)
    # A different --set is a different trial, although the values are the same.
    other = Study(params=one.params, trials=1, runner=FAKE, sets=("controller.T=0.16",))
    assert run_study(other, tmp_path, client=client, progress=False).executed == 3
    assert len(read_results(tmp_path / "results.csv")) == 12


# ---------------------------------------------------------------------------------------
# Parsing and validation (no cluster).


def test_param_specs_parse_to_typed_values():
    t = parse_param("controller.T=0.1:0.3:5")
    assert t.values == tuple(np.linspace(0.1, 0.3, 5).tolist()) and t.bounds == (0.1, 0.3)
    d = parse_param(" controller.d = 0.8, 1.2 ,1.6")
    assert (d.key, d.values, d.bounds) == ("controller.d", (0.8, 1.2, 1.6), None)
    assert parse_param("controller.d=1,2").values == (1.0, 2.0)  # A float key: 1 is 1.0.
    assert parse_param("controller.priority=position,force").values == ("position", "force")
    assert parse_param("ligaments.acl.enabled=true,false").values == (True, False)
    assert parse_param("environment.surface_offset_m=-1e-3:1e-3:3").values == (-1e-3, 0.0, 1e-3)


@pytest.mark.parametrize(
    "spec, message",
    [
        ("controller.T", "--param 'controller.T': expected KEY=LO:HI:N or KEY=V1,V2,..."),
        ("=1,2", "--param '=1,2': expected KEY=LO:HI:N"),
        ("controller.T=0.1:0.3", "controller.T: range '0.1:0.3' must be LO:HI:N"),
        ("controller.T=a:0.3:5", "controller.T: range 'a:0.3:5': LO and HI must be numbers"),
        ("controller.T=0.1:0.3:0", "controller.T: range '0.1:0.3:0': N must be a whole number"),
        ("controller.T=0.1:0.3:2.5", "controller.T: range '0.1:0.3:2.5': N must be a whole"),
        ("controller.d=1,,2", "controller.d: empty value in list"),
        ("seed=1,2", "seed: is set per trial"),
    ],
)
def test_bad_param_syntax_names_the_key(spec, message):
    with pytest.raises(SweepError) as e:
        parse_param(spec)
    assert str(e.value).startswith(message) and "\n" not in str(e.value)


@pytest.mark.parametrize(
    "study, message",
    [
        (Study(params=(parse_param("controller.Tee=1,2"),)), "controller.Tee: unknown key"),
        (Study(params=(parse_param("controller.T=-1,0.2"),)), "controller.T: -1 is out of range"),
        (
            Study(params=(parse_param("controller.priority=position,sideways"),)),
            "controller.priority:",
        ),
        (Study(sets=("sensor.noise=1",)), "sensor.noise: unknown key"),
        (Study(surface_jitter_m=0.06), "--surface-jitter 0.06: environment.surface_offset_m:"),
    ],
)
def test_unknown_keys_and_bad_values_fail_at_planning(study, message):
    with pytest.raises(ScenarioError) as e:
        plan(study)
    assert str(e.value).startswith(message) and "\n" not in str(e.value)


def test_bad_study_arguments_name_the_flag():
    p = parse_param("controller.d=1,2")
    with pytest.raises(SweepError, match="controller.d: given twice"):
        Study(params=(p, p))
    with pytest.raises(SweepError, match="--trials 0"):
        Study(trials=0)
    with pytest.raises(SweepError, match="seed: is set per trial"):
        Study(sets=("seed=3",))
    with pytest.raises(SweepError, match="--runner 'nope'"):
        plan(Study(runner="nope"))


def test_random_points_are_seeded_and_within_the_ranges():
    params = (
        parse_param("controller.T=0.1:0.3:5"),
        parse_param("controller.priority=position,force"),
    )
    points = Study(params=params, random=20, seed=3).points()
    assert len(points) == 20
    assert all(0.1 <= p["controller.T"] <= 0.3 for p in points)
    assert {p["controller.priority"] for p in points} == {"position", "force"}
    assert points == Study(params=params, random=20, seed=3).points()
    assert points != Study(params=params, random=20, seed=4).points()
    assert len(Study(params=params).points()) == 10  # The grid: 5 x 2.


def test_trials_share_seeds_and_surfaces_across_points_and_ids_are_stable():
    study = Study(
        params=(parse_param("controller.d=0.8,1.2"),), trials=3, seed=5, surface_jitter_m=1e-3
    )
    trials = plan(study)
    assert [t.seed for t in trials] == [5, 6, 7, 5, 6, 7]
    offsets = [t.surface_offset_m for t in trials]
    assert offsets[:3] == offsets[3:] and len(set(offsets[:3])) == 3
    assert all(abs(o) <= 1e-3 for o in offsets) and offsets[0] == surface_jitter(5, 1e-3)
    ids = [t.trial_id for t in trials]
    assert len(set(ids)) == 6 and ids == [t.trial_id for t in plan(study)]
    # What a trial is does not depend on the order the keys were given in.
    a = Study(params=(parse_param("controller.d=1.2"), parse_param("controller.T=0.2")))
    b = Study(params=(parse_param("controller.T=0.2"), parse_param("controller.d=1.2")))
    assert plan(a)[0].trial_id == plan(b)[0].trial_id
    assert "controller.d=1.2" in plan(a)[0].overrides() and "seed=0" in plan(a)[0].overrides()


# ---------------------------------------------------------------------------------------
# The command line.


def test_script_exits_2_with_one_line_before_any_cluster_starts(tmp_path):
    proc = run_script(
        "scripts/sweep.py",
        *("--param", "controller.T=0.1:0.3:3", "--param", "controller.Tee=1,2"),
        *("--out", str(tmp_path)),
        timeout=60,
    )
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: controller.Tee: unknown key"), lines
    assert not (tmp_path / "results.csv").exists()


def test_main_bad_syntax_exits_2_without_a_cluster(monkeypatch, capsys):
    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started")

    monkeypatch.setattr(runner, "open_client", no_cluster)
    assert cli.main(["--param", "controller.T=0.1:0.3"]) == 2
    assert capsys.readouterr().err == "error: controller.T: range '0.1:0.3' must be LO:HI:N\n"


def test_main_runs_a_study_on_an_existing_scheduler(client, tmp_path, capsys):
    args = ["--runner", FAKE, "--out", str(tmp_path), "--no-progress", "--trials", "2"]
    args += ["--param", "controller.d=0.8,1.2", "--param", "controller.T=0.1:0.2:3"]
    args += ["--scheduler", client.scheduler.address]
    assert cli.main(args) == 0
    assert "12 run, 0 skipped, 0 with errors" in capsys.readouterr().out
    assert (tmp_path / "force_error_mean_n.png").exists()
    assert cli.main(args) == 0
    assert "0 run, 12 skipped" in capsys.readouterr().out
    # An unknown measure names itself after the results are safe, and lists the known.
    assert cli.main([*args, "--measure", "force_error_mean"]) == 2
    assert "known: force_error_mean_n, wall_time_s\n" in capsys.readouterr().err


def test_main_starts_and_closes_an_embedded_cluster(tmp_path, capsys):
    args = ["--runner", FAKE, "--out", str(tmp_path), "--no-progress", "--workers", "1"]
    args += ["--param", "controller.d=0.8:1.6:3", "--random", "4", "--trials", "2"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "on a local cluster of 1 workers" in out and "8 run" in out
    assert (tmp_path / "force_error_mean_n.png").exists()
