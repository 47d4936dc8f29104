"""The Python package `mrtb` (docs/python.md): runs and campaigns from a dict or a file, tables and
event logs as DataFrames, and the tool's one-line errors as exceptions. Run by ctest (label python)
with /usr/bin/python3 -m pytest and PYTHONPATH=build/python."""
import os

import pytest

import mrtb

SRC = os.environ["MRTB_SOURCE_DIR"]
STUDY = os.path.join(SRC, "configs/scenarios/known_visit_10target_300.csv")
EXAMPLES = os.path.join(SRC, "examples/python-allocator")
MODULES = os.path.join(SRC, "tests/python/modules")


def config(allocator, trials=3, channel=None):
    return {
        "mission": {"grid_size": 19, "robots": 4, "scenario_file": STUDY, "num_trials": trials},
        "allocator": allocator,
        "channel": channel or {"model": "bernoulli", "p": 0.25, "protected": ["collision_intent"]},
    }


GREEDY = {"name": "python", "module": "greedy_claim", "class": "GreedyClaim", "path": EXAMPLES,
          "params": {"tie_break": "random"}}


def test_run_from_a_dict_loads_the_tables(tmp_path):
    folder = mrtb.run(config(GREEDY), transport="inproc", out=tmp_path / "run")
    assert folder == str(tmp_path / "run")
    t = mrtb.load_run(folder)
    assert set(t) >= {"trial_summary", "system_performance", "robot_performance", "target_performance"}
    ts = t["trial_summary"]
    assert list(ts["trial_id"]) == [0, 1, 2]
    assert set(ts["algorithm"]) == {"greedy_claim.GreedyClaim"}
    assert set(ts["status"]) == {"ok"}
    assert len(t["robot_performance"]) == 3 * 4


def test_dds_equals_inproc_through_the_package(tmp_path):
    a = mrtb.load_run(mrtb.run(config(GREEDY, trials=2), transport="inproc", out=tmp_path / "a"))
    b = mrtb.load_run(mrtb.run(config(GREEDY, trials=2), transport="dds", out=tmp_path / "b"))
    for name in ("trial_summary", "system_performance", "robot_performance", "link_performance"):
        assert a[name].equals(b[name]), name


def test_events_agree_with_the_tables(tmp_path):
    folder = mrtb.run(config({"name": "hipc", "bundle_length": 3}, trials=1), transport="inproc",
                      out=tmp_path / "run")
    ev = mrtb.events(os.path.join(folder, "trials", "trial_0"))
    end = ev[ev.kind == "E"].iloc[0]
    assert end.status == "ok"
    robots = mrtb.load_run(folder)["robot_performance"]
    moves = ev[ev.kind == "M"].groupby("robot").size()
    assert [int(moves.get(r, 0)) for r in robots.robot_id] == list(robots.steps_total)
    assert int(end.events) == int((ev.kind == "S").sum())
    assert set(ev[ev.kind == "F"].fate) <= {"delivered", "dropped"}
    channel = ev[ev.kind == "N"].iloc[0]  # the channel and clock record: the loss model with its parameters
    assert channel.delay_kind in {"fixed", "uniform", "normal"} and isinstance(channel.loss, str) and channel.loss


def test_a_bad_module_is_a_config_error_with_the_tools_line(tmp_path):
    bad = dict(GREEDY, module="no_such_module")
    with pytest.raises(mrtb.ConfigError) as e:
        mrtb.run(config(bad), transport="inproc", out=tmp_path / "run")
    msg = str(e.value)
    assert "\n" not in msg
    assert "'allocator.module'" in msg and "cannot import 'no_such_module'" in msg
    assert e.value.returncode == 2
    assert not (tmp_path / "run").exists()


def test_failed_trials_raise_with_the_folder(tmp_path):
    thrower = {"name": "python", "module": "thrower", "class": "Thrower", "path": MODULES,
               "params": {"throw_in": "choose_goal", "throw_at": 2}}
    with pytest.raises(mrtb.TrialsFailed) as e:
        mrtb.run(config(thrower, trials=1), transport="inproc", out=tmp_path / "run")
    assert e.value.folder == str(tmp_path / "run")
    ts = mrtb.load_run(e.value.folder)["trial_summary"]
    assert ts.error[0] == ("allocator plugin PYTHON: choose_goal: ZeroDivisionError: "
                           "integer division or modulo by zero")


def test_campaign_and_analyze(tmp_path):
    camp = {
        "campaign": "py-package",
        "base": {"mission": {"grid_size": 19, "robots": 4},
                 "allocator": {k: v for k, v in GREEDY.items() if k != "name"}},
        "factors": {"scenario_sets": [{"name": "t10", "file": STUDY, "num_trials": 4}],
                    "allocators": ["hipc", "plugin"], "bundle_lengths": [1, 3],
                    "channels": [{"name": "ideal", "model": "ideal"},
                                 {"name": "bernoulli_0.25", "model": "bernoulli", "p": 0.25}]},
    }
    folder = mrtb.campaign(camp, transport="inproc", out=tmp_path / "camp")
    t = mrtb.load_campaign(folder)
    assert len(t["system_performance"]) == 4 * 2 * 2 * 2
    assert set(t["trial_summary"].algorithm) == {"HIPC", "greedy_claim.GreedyClaim"}
    a = mrtb.analyze(folder, args=["--resamples", "200", "--reps", "2", "--folds", "2", "--no-figures"])
    q = a["q_values"]
    assert set(q.allocator) == {"HIPC", "greedy_claim.GreedyClaim"}
    assert set(q.B) == {1, 3}


def test_missing_folders_are_errors(tmp_path):
    with pytest.raises(mrtb.Error):
        mrtb.load_run(tmp_path / "nothing")
    with pytest.raises(mrtb.Error):
        mrtb.events(tmp_path / "nothing")
