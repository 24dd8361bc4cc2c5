"""Monte Carlo campaigns: descriptions, seeding, split-independent execution (threads, chunks,
a real Dask cluster), resume after an interruption, validation before any run, the report."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

pd = pytest.importorskip("pandas", reason="campaigns need pandas (the campaign extra)")
pytest.importorskip("pyarrow", reason="campaigns need pyarrow (the campaign extra)")

import uavtrack as ut  # noqa: E402
from uavtrack import analysis  # noqa: E402
from uavtrack.campaign import (  # noqa: E402
    METRICS,
    Campaign,
    CampaignError,
    add_cli_parser,
    choice,
    chunk_path,
    constant,
    normal,
    run_campaign,
    run_chunk,
    run_cli,
    run_metrics,
    uniform,
)
from uavtrack.campaign import report as campaign_report  # noqa: E402

CAMPAIGNS = Path(__file__).resolve().parents[1] / "campaigns"

TOML = """
name = "tiny"
preset = "hover"
controllers = ["pd", "gs-pd"]
runs = 6
seed = 11
record_rate_hz = 20.0
chunk_size = 2

[scenario]
duration_s = 4.0

[params]
mass_kg = { uniform = [0.9, 1.1], relative = true }
inertia_kgm2 = { normal = [1.0, 0.05], relative = true }
disturbance_force_scale = { uniform = [0.0, 2.0] }
pixel_std_px = { uniform = [0.0, 0.7] }
initial_position = { uniform = [[0.5, 0.5, -4.0], [1.5, 1.5, -3.0]] }
camera_rate_hz = { choice = [50, 100] }
target_path = "static"
"""

TINY = Campaign(
    name="tiny",
    preset="hover",
    controllers=("pd", "gs-pd"),
    runs=6,
    seed=11,
    record_rate_hz=20.0,
    chunk_size=2,
    scenario={"duration_s": 4.0},
    params={
        "mass_kg": uniform(0.9, 1.1, relative=True),
        "inertia_kgm2": normal(1.0, 0.05, relative=True),
        "disturbance_force_scale": uniform(0.0, 2.0),
        "pixel_std_px": uniform(0.0, 0.7),
        "initial_position": uniform([0.5, 0.5, -4.0], [1.5, 1.5, -3.0]),
        "camera_rate_hz": choice([50.0, 100.0]),
        "target_path": constant("static"),
    },
)


def _never_simulate(*args, **kwargs):
    raise AssertionError("a simulation ran although the campaign is invalid")


# --- descriptions and sampling -------------------------------------------------------------


def test_toml_file_equals_the_python_description(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TOML)
    from_file = Campaign.from_toml(path)
    assert from_file == TINY
    assert Campaign.from_dict(TINY.to_dict()) == TINY


def test_run_i_samples_from_default_rng_of_seed_and_i():
    c = Campaign(
        runs=3,
        seed=5,
        params={
            # drawn in Scenario field order, whatever the order here
            "mass_kg": uniform(0.9, 1.1, relative=True),
            "initial_position": uniform([0.0, 0.0, -4.0], [1.0, 2.0, -3.0]),
        },
    )
    base = c.base
    for run in range(3):
        rng = np.random.default_rng([5, run])
        position = rng.uniform([0.0, 0.0, -4.0], [1.0, 2.0, -3.0])  # initial_position precedes mass_kg
        mass = base.mass_kg * rng.uniform(0.9, 1.1)
        sample = c.sample(run)
        assert sample["initial_position"] == tuple(position)
        assert sample["mass_kg"] == mass
    assert c.sample(0) != c.sample(1)


def test_scalar_arguments_apply_to_every_component_independently():
    c = Campaign(runs=50, params={"inertia_kgm2": uniform(0.8, 1.2, relative=True)})
    base = np.array(c.base.inertia_kgm2)
    draws = np.array([c.sample(i)["inertia_kgm2"] for i in range(50)]) / base
    assert np.all((draws >= 0.8) & (draws <= 1.2))
    assert not np.allclose(draws[:, 0], draws[:, 1])  # one draw per component


def test_choice_and_constant_give_only_their_values():
    c = Campaign(
        runs=40,
        params={
            "target_path": choice(["static", "circle"]),
            "disturbance": constant("none"),
            "initial_position": choice([[1.0, 0.8, -4.0], [1.0, 2.0, -3.0]]),
        },
    )
    samples = [c.sample(i) for i in range(40)]
    assert {s["target_path"] for s in samples} == {"static", "circle"}
    assert {s["disturbance"] for s in samples} == {"none"}
    assert {s["initial_position"] for s in samples} == {(1.0, 0.8, -4.0), (1.0, 2.0, -3.0)}


def test_every_controller_flies_the_same_sampled_scenario():
    pd_run, gs_run = TINY.scenarios(4)
    assert (pd_run.controller, gs_run.controller) == ("pd", "gs-pd")
    assert pd_run.replace(controller="gs-pd") == gs_run
    assert pd_run.seed == TINY.seed


# --- execution -----------------------------------------------------------------------------


def test_a_row_replays_alone_from_its_run_index():
    table = run_chunk(TINY, [2, 3], threads=2)
    pd_run = TINY.scenarios(3)[0]
    alone = ut.simulate_batch([pd_run], streams=[3])[0]
    row = table[(table["run"] == 3) & (table["controller"] == "pd")].iloc[0]
    expected = run_metrics(alone)
    for name in METRICS:
        if isinstance(expected[name], str):
            assert row[name] == expected[name]
        else:
            assert row[name] == expected[name] or (math.isnan(row[name]) and math.isnan(expected[name])), name
    # The metrics are the analysis module's, on the second half of the run.
    stats = analysis.steady_state(alone)
    assert row["z_accuracy"] == stats["z"].accuracy
    assert row["x_mean"] == stats["x"].mean
    assert row["min_height_m"] == float(np.min(-alone.position[:, 2]))
    assert row["visible_fraction"] == 1.0
    assert row["param.mass_kg"] == pd_run.mass_kg
    assert row["param.initial_position[2]"] == pd_run.initial_position[2]


def test_the_table_does_not_depend_on_threads_or_chunks(tmp_path):
    one = run_campaign(TINY, tmp_path / "one", threads=1)
    two = run_campaign(TINY, tmp_path / "two", threads=2)
    pd.testing.assert_frame_equal(one, two)
    in_memory = run_campaign(dataclasses.replace(TINY, chunk_size=4), threads=2)
    pd.testing.assert_frame_equal(one, in_memory, check_dtype=False)
    assert list(one[["run", "controller"]].itertuples(index=False, name=None)) == [
        (run, c) for run in range(6) for c in ("gs-pd", "pd")
    ]
    assert one["status"].eq("ok").all()
    # Sensor noise differs between runs (stream i), not between the controllers of a run.
    assert one["x_accuracy"].nunique() == len(one)
    on_disk = pd.read_parquet(tmp_path / "one" / "results.parquet")
    pd.testing.assert_frame_equal(one, on_disk)
    from_csv = pd.read_csv(tmp_path / "one" / "results.csv")
    np.testing.assert_array_equal(from_csv["z_accuracy"], one["z_accuracy"])


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.filterwarnings("ignore::ResourceWarning")
@pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning")
def test_a_dask_cluster_gives_the_same_table(tmp_path):
    distributed = pytest.importorskip(
        "distributed", reason="Dask campaigns need dask.distributed (the campaign extra)"
    )
    local = run_campaign(TINY, tmp_path / "local", threads=1)
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0"
    )
    with cluster, distributed.Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        remote = run_campaign(TINY, tmp_path / "dask", client=client)
        # A scheduler address (uavtrack campaign --scheduler ADDRESS): a client of its own.
        by_address = run_campaign(TINY, client=cluster.scheduler_address)
    pd.testing.assert_frame_equal(local, remote)
    pd.testing.assert_frame_equal(local, by_address, check_dtype=False)


def test_resume_after_an_interruption_gives_the_uninterrupted_table(tmp_path):
    reference = run_campaign(TINY, tmp_path / "reference")

    def interrupt_after_two(index):
        if index == 1:
            raise KeyboardInterrupt

    out = tmp_path / "interrupted"
    with pytest.raises(KeyboardInterrupt):
        run_campaign(TINY, out, threads=1, on_chunk=interrupt_after_two)
    assert sorted(p.name for p in (out / "chunks").iterdir()) == [
        "chunk-00000.parquet",
        "chunk-00001.parquet",
    ]
    with pytest.raises(CampaignError, match="resume"):
        run_campaign(TINY, out)

    ran = []
    resumed = run_campaign(TINY, out, resume=True, on_chunk=ran.append)
    assert ran == [2]  # only the missing chunk ran
    pd.testing.assert_frame_equal(reference, resumed)

    # A lost chunk file is recomputed, the same.
    chunk_path(out, 0).unlink()
    ran.clear()
    pd.testing.assert_frame_equal(reference, run_campaign(TINY, out, resume=True, on_chunk=ran.append))
    assert ran == [0]

    # The directory belongs to its campaign.
    other = dataclasses.replace(TINY, seed=12)
    with pytest.raises(CampaignError, match="differs in: seed"):
        run_campaign(other, out, resume=True)


# --- validation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"params": {"mas_kg": {"uniform": [1, 2]}}},
            r"params\.mas_kg: unknown Scenario field \(did you mean 'mass_kg'\?\)",
        ),
        ({"scenario": {"durations": 3.0}}, r"scenario\.durations: unknown Scenario field"),
        ({"runs": -5}, r"runs must be a positive integer, got -5"),
        ({"chunk_size": 0}, r"chunk_size must be a positive integer"),
        ({"seed": -1}, r"seed must be an integer >= 0"),
        ({"controllers": ["pd", "lqr"]}, r"controllers: unknown controller 'lqr'"),
        ({"preset": "hoover"}, r"preset: unknown preset 'hoover' \(did you mean 'hover'\?\)"),
        ({"params": {"mass_kg": {"uniform": [1.1, 0.9]}}}, r"params\.mass_kg: uniform needs low <= high"),
        ({"params": {"mass_kg": {"uniform": [1.0]}}}, r"params\.mass_kg: uniform takes \[low, high\]"),
        ({"params": {"mass_kg": {"normal": [2.0, -0.1]}}}, r"params\.mass_kg: normal needs std >= 0"),
        (
            {"params": {"mass_kg": {"gaussian": [2.0, 0.1]}}},
            r"params\.mass_kg: unknown distribution key 'gaussian'",
        ),
        (
            {"params": {"mass_kg": {"uniform": [1, 2], "choice": [1]}}},
            r"params\.mass_kg: a distribution needs exactly one",
        ),
        (
            {"params": {"initial_position": {"uniform": [[0, 0], [1, 1]]}}},
            r"params\.initial_position: .* 3 numbers",
        ),
        (
            {"params": {"target_path": {"uniform": [0, 1]}}},
            r"params\.target_path: a str field takes only choice or constant",
        ),
        ({"params": {"target_path": {"choice": []}}}, r"params\.target_path: choice takes a non-empty list"),
        (
            {"params": {"disturbance_force_N": {"uniform": [0.9, 1.1], "relative": True}}},
            r"params\.disturbance_force_N: relative",
        ),
        ({"params": {"controller": "pd"}}, r"params\.controller: not a campaign parameter"),
        ({"params": {"seed": 3}}, r"params\.seed: not a campaign parameter"),
        ({"scenario": {"mass_kg": -2.0}}, r"scenario: mass_kg must be finite and > 0"),
        ({"record_rate_hz": 0.0}, r"record_rate_hz must be > 0"),
        ({"formats": ["xlsx"]}, r"formats must be"),
        ({"run": 5}, r"run: unknown campaign key \(did you mean 'runs'\?\)"),
    ],
)
def test_a_bad_description_names_its_key(change, message, monkeypatch):
    monkeypatch.setattr("uavtrack.campaign.run.simulate_batch", _never_simulate)
    config = {**TINY.to_dict(), **change}
    with pytest.raises(CampaignError, match=message):
        Campaign.from_dict(config)


def test_a_bad_sampled_value_fails_before_any_run(monkeypatch, tmp_path):
    # normal(2.2, 1.0) draws a negative mass in some run: found before anything runs.
    c = Campaign(runs=50, params={"mass_kg": normal(2.2, 1.0)}, scenario={"duration_s": 1.0})
    monkeypatch.setattr("uavtrack.campaign.run.simulate_batch", _never_simulate)
    with pytest.raises(
        CampaignError, match=r"run \d+ \(mass_kg = -[0-9.]+\): mass_kg must be finite and > 0"
    ):
        run_campaign(c, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_the_example_campaigns_are_valid():
    small = Campaign.from_toml(CAMPAIGNS / "small.toml")
    small.check()
    assert small.runs == 40
    assert small.base.duration_s == 20.0
    hover = Campaign.from_toml(CAMPAIGNS / "hover_1000.toml")
    assert (hover.runs, hover.preset, set(hover.controllers)) == (1000, "hover", {"pd", "gs-pd"})
    assert hover.base.duration_s == 60.0
    hover.check()


# --- report and command line ---------------------------------------------------------------


def test_the_report_counts_what_the_table_says(tmp_path):
    table = run_campaign(TINY, threads=2)
    # One made-up failure: a failed GS-PD run counts as worse than PD's.
    table.loc[(table["run"] == 0) & (table["controller"] == "gs-pd"), "status"] = "diverged"
    summary = campaign_report.summarize(table)
    wide = table.pivot(index="run", columns="controller", values="z_accuracy")
    gs = wide["gs-pd"].where(wide.index != 0, np.inf)
    assert summary["paired"]["z"]["gs-pd_better"] == pytest.approx(np.mean(gs < wide["pd"]))
    assert summary["failures"]["gs-pd"] == {
        "runs": 6,
        "failed": 1,
        "rate": 1 / 6,
        "statuses": {"diverged": 1},
    }
    assert summary["accuracy"]["pd"]["z"]["median"] == pytest.approx(np.median(wide["pd"]))
    written = campaign_report.write_report(table, tmp_path, TINY)
    assert {p.name for p in written} == {
        "accuracy.png",
        "failures.png",
        "robustness_map.png",
        "paired_accuracy.png",
        "report.md",
    }
    text = (tmp_path / "report.md").read_text()
    assert f"{100 * summary['paired']['z']['gs-pd_better']:.1f} % of 6 paired runs" in text
    assert "| GS-PD | 6 | 1 | 16.7 % | diverged: 1 |" in text


def _cli(argv):
    parser = argparse.ArgumentParser(prog="uavtrack")
    add_cli_parser(parser.add_subparsers(dest="command", required=True))
    return run_cli(parser.parse_args(argv))


def test_the_command_line_runs_resumes_and_reports(tmp_path, capsys):
    config = tmp_path / "tiny.toml"
    config.write_text(TOML)
    out = tmp_path / "out"
    assert _cli(["campaign", str(config), "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "z: GS-PD better than PD in" in printed
    for name in ("results.parquet", "results.csv", "report.md", "robustness_map.png", "manifest.json"):
        assert (out / name).is_file(), name
    assert len(list((out / "chunks").glob("chunk-*.parquet"))) == 3
    # Again without --resume: refused; with it: nothing left to run, the same table.
    assert _cli(["campaign", str(config), "--out", str(out), "--no-progress"]) == 2
    assert "--resume" in capsys.readouterr().err
    before = pd.read_parquet(out / "results.parquet")
    assert _cli(["campaign", str(config), "--out", str(out), "--resume", "--no-progress"]) == 0
    pd.testing.assert_frame_equal(before, pd.read_parquet(out / "results.parquet"))


def test_the_command_line_reports_a_bad_file(tmp_path, capsys):
    config = tmp_path / "bad.toml"
    config.write_text(TOML.replace("runs = 6", "runs = 0"))
    assert _cli(["campaign", str(config), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert "runs must be a positive integer, got 0" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
