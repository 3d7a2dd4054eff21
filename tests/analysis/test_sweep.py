"""Sweeps on Dask: the same rows as sequential runs, failures kept, resumable; sweep files; the plot."""

import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ballplate.analysis import sweep as sweeps

SMALL = textwrap.dedent("""
    [sweep]
    name = "small"
    samples = 3
    seed = 7
    stop_time = 20.0

    [axes]
    "plant.xb0" = { uniform = [-0.03, 0.03] }
    "plant.ye0" = { uniform = [0.25, 0.45] }
    "controller.q_psi" = { grid = [10.0, -50.0] }
""")


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "small.toml"
    path.write_text(SMALL)
    return sweeps.load(path)


@pytest.fixture(scope="module")
def build_dir(fmus):
    return Path(fmus["BallPlatePlant"]).parent


@pytest.fixture(scope="module")
def kept_runs(tmp_path_factory):
    return tmp_path_factory.mktemp("runs")


@pytest.fixture(scope="module")
def dask_rows(small, build_dir, tmp_path_factory, kept_runs):
    out = tmp_path_factory.mktemp("out") / "small.parquet"
    return out, sweeps.run_sweep(small, build_dir, out, workers=2, progress=False, keep_runs=kept_runs)


def same(a, b):
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def test_a_sweep_on_two_workers_gives_exactly_the_rows_of_the_same_runs_in_sequence(small, build_dir, dask_rows):
    _, rows = dask_rows
    base, data = sweeps.prepare(small, build_dir)
    sequential = [sweeps.run_one(r, base, small.stop_time, small.step, data) for r in small.runs()]
    assert len(rows) == len(sequential) == 6
    for got, want in zip(rows, sequential):
        for key in want:
            if key != "wall_time":
                assert same(got[key], want[key]), (key, got[key], want[key])


def test_failed_runs_are_rows_with_their_message_and_the_others_converge(dask_rows):
    _, rows = dask_rows
    failed = [r for r in rows if r["error"]]
    assert [r["controller.q_psi"] for r in failed] == [-50.0] * 3
    assert all("q_psi = -50.0: must be in [0, 10000]" in r["error"] and not r["converged"] for r in failed)
    ok = [r for r in rows if not r["error"]]
    assert all(
        r["converged"] and 5 < r["t_1e6"] < 20 and r["sim_time"] == pytest.approx(r["t_1e6"], abs=2e-3) for r in ok
    )


def test_results_are_in_parquet_and_csv_with_the_same_rows(dask_rows):
    out, rows = dask_rows
    pq = sweeps.read_results(out)
    csv = sweeps.read_results(out.with_suffix(".csv"))
    assert sorted(pq["run"].tolist()) == sorted(csv["run"].tolist()) == list(range(6))
    assert pq["t_1e6"].tolist() == pytest.approx([r["t_1e6"] for r in rows], nan_ok=True)


def test_the_csv_reads_back_as_the_rows_in_memory_also_for_failed_runs(dask_rows):
    out, rows = dask_rows
    back = {r["run"]: r for r in sweeps.read_rows(out.with_suffix(".csv"))}
    assert any(r["error"] for r in rows)
    for r in rows:
        for key, value in r.items():
            assert same(back[r["run"]][key], value), (r["run"], key, back[r["run"]][key], value)


def test_an_interrupted_sweep_resumes_with_the_rows_it_kept(small, build_dir, dask_rows, tmp_path):
    out, rows = dask_rows
    csv = tmp_path / "small.csv"
    lines = out.with_suffix(".csv").read_text().splitlines(keepends=True)
    csv.write_text("".join(lines[:3]))  # header and two finished runs, as after an interruption
    kept = {int(float(line.split(",")[0])) for line in lines[1:3]}
    resumed = sweeps.run_sweep(small, build_dir, tmp_path / "small.parquet", workers=2, resume=True, progress=False)
    assert [r["run"] for r in resumed] == list(range(6))
    by_run = {r["run"]: r for r in rows}
    for r in resumed:
        assert same(r["t_1e6"], by_run[r["run"]]["t_1e6"]) and r["error"] == by_run[r["run"]]["error"]
    assert len(csv.read_text().splitlines()) == 7 and kept <= {r["run"] for r in resumed}


def test_runs_are_seeded_and_cross_every_grid_value_with_the_samples(small):
    runs = small.runs()
    assert runs == small.runs()
    assert [r["controller.q_psi"] for r in runs] == [10.0] * 3 + [-50.0] * 3
    assert all(-0.03 <= r["plant.xb0"] <= 0.03 and 0.25 <= r["plant.ye0"] <= 0.45 for r in runs)


def test_the_builtin_robustness_sweep_has_400_starts_in_the_box():
    runs = sweeps.load("robustness").runs()
    assert len(runs) == 400
    assert all(abs(r["plant.theta_e0"]) <= math.pi / 4 and abs(r["plant.xe0"]) <= 0.1 for r in runs)


@pytest.mark.parametrize(
    "text, word",
    [
        ("[sweep]\nsampels = 3\n", "sampels"),
        ('[axes]\n"plant.xb0" = { normal = [0, -1] }\n', "plant.xb0"),
        ('[axes]\n"plant.xb0" = { lognormal = [0, 1] }\n', "plant.xb0"),
        ('[axes]\n"xb0" = { grid = [0.0] }\n', "xb0"),
        ("[sweeep]\n", "sweeep"),
    ],
)
def test_a_bad_sweep_file_is_one_error_naming_the_key(tmp_path, text, word):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(sweeps.SweepError, match=word):
        sweeps.load(f)


def test_sweep_plot_draws_the_map_and_distributions(dask_rows, tmp_path):
    out, _ = dask_rows
    png = sweeps.plot_results(out, tmp_path / "map.png")
    assert png.stat().st_size > 20_000


def test_kept_runs_can_be_replayed_and_animated_also_the_failed_ones(dask_rows, kept_runs, tmp_path):
    from ballplate.analysis.animate import animate_csv
    from ballplate.analysis.plot import read_run_csv

    _, rows = dask_rows
    for r in rows:
        name = f"run-{r['run']}" + (".partial.csv" if r["error"] else ".csv")
        csv = kept_runs / name
        assert csv.is_file() and (kept_runs / f"run-{r['run']}.run.json").is_file(), name
        _, data = read_run_csv(csv)
        if not r["error"]:
            assert data[-1, 0] == pytest.approx(r["sim_time"])  # the run up to where it stopped
    failed = next(r for r in rows if r["error"])
    a = animate_csv(kept_runs / f"run-{failed['run']}.partial.csv", tmp_path / "failed.gif", 10.0, 1.0)
    assert a.frames >= 1 and a.path.stat().st_size > 0


LINKED = textwrap.dedent("""
    [axes]
    "plant.sensor_noise" = { grid = [0.0, 1e-4, 1e-3], with = { "controller.eps_stop" = [1e-6, 5e-4, 5e-3] } }
    "plant.motor_lag" = { grid = [0.0, 0.01] }
""")


def test_a_with_axis_is_set_alongside_its_grid_value_by_value_not_crossed(tmp_path):
    f = tmp_path / "linked.toml"
    f.write_text(LINKED)
    runs = sweeps.load(f).runs()
    assert len(runs) == 6
    pairs = {(r["plant.sensor_noise"], r["controller.eps_stop"]) for r in runs}
    assert pairs == {(0.0, 1e-6), (1e-4, 5e-4), (1e-3, 5e-3)}


def test_a_with_list_of_the_wrong_length_is_one_error_naming_both_axes(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[axes]\n"plant.motor_lag" = { grid = [0.0, 0.01], with = { "controller.motor_lag" = [0.0] } }\n')
    with pytest.raises(sweeps.SweepError, match="plant.motor_lag.*controller.motor_lag"):
        sweeps.load(f)


def test_the_builtin_imperfections_sweep_crosses_the_four_imperfections_from_three_starts():
    runs = sweeps.load("imperfections").runs()
    assert len(runs) == 5 * 4 * 4 * 4 * 3
    assert {r["plant.rolling_ratio"] for r in runs} == {0.45, 0.475, 0.5, 0.525, 0.55}
    assert {r["plant.sensor_delay"] for r in runs} == {0, 1, 2, 3}
    assert max(r["plant.sensor_noise"] for r in runs) == 1e-3 and max(r["plant.motor_lag"] for r in runs) == 0.05
    assert all(r["controller.motor_lag"] == r["plant.motor_lag"] for r in runs)  # the controller is told the lag
    assert all(r["controller.eps_stop"] >= 5 * r["plant.sensor_noise"] for r in runs)  # a band above the noise
    nominal = [r for r in runs if r["plant.xb0"] == 0.03]
    assert len(nominal) == 320 and all(
        (r["plant.yb0"], r["plant.xe0"], r["plant.ye0"]) == (-0.02, 0.10, 0.28) for r in nominal
    )


def test_settle_lets_a_run_go_on_after_the_controller_has_stopped(small, build_dir):
    base, data = sweeps.prepare(small, build_dir)
    settings = dict(small.runs()[0], **{"controller.q_psi": 10.0})
    at_stop = sweeps.run_one(settings, base, small.stop_time, small.step, data)
    settled = sweeps.run_one(settings, base, small.stop_time, small.step, data, settle=0.5)
    assert at_stop["converged"] and settled["converged"]
    assert settled["sim_time"] == pytest.approx(at_stop["sim_time"] + 0.5, abs=1e-9)
    assert settled["final_chi"] <= settled["band"] and settled["restarts"] == 0


def _gridded_results(tmp_path):
    rows, k = [], 0
    for ratio in (0.45, 0.5, 0.55):
        for lag in (0.0, 0.05):
            for noise, eps in ((0.0, 1e-6), (1e-3, 5e-3)):
                for delay in (0, 3):
                    fail = ratio == 0.45 and delay == 3
                    rows.append(
                        {
                            "run": k,
                            "plant.rolling_ratio": ratio,
                            "plant.motor_lag": lag,
                            "plant.sensor_noise": noise,
                            "plant.sensor_delay": delay,
                            "controller.eps_stop": eps,
                            "converged": not fail,
                            "left_board": False,
                            "holding": False,
                            "final_chi": 2 * eps + lag * 1e-4,
                            "error": "",
                        }
                    )
                    k += 1
    path = tmp_path / "grid.parquet"
    sweeps.write_parquet(rows, list(rows[0]), path)
    return path


def test_a_gridded_sweep_maps_consecutive_pairs_of_its_own_axes_not_the_ones_set_alongside(tmp_path):
    r = sweeps.read_results(_gridded_results(tmp_path))
    settings = [c for c in r if c not in sweeps.METRICS and c != "run"]
    assert sweeps.report.default_maps(r, settings) == [
        ("plant.rolling_ratio", "plant.motor_lag"),
        ("plant.sensor_noise", "plant.sensor_delay"),
    ]
    assert sweeps.report.failed(r).sum() == 4  # ratio 0.45 with delay 3: 2 lags x 2 noises


def test_sweep_plot_draws_the_maps_of_a_gridded_sweep(tmp_path):
    png = sweeps.plot_results(_gridded_results(tmp_path), tmp_path / "maps.png")
    assert png.stat().st_size > 20_000


IDEAL = {"plant.rolling_ratio": 0.5, "plant.sensor_noise": 0.0, "plant.motor_lag": 0.0, "plant.sensor_delay": 0}


def test_the_builtin_each_alone_sweep_has_one_imperfection_per_run_at_the_issues_sizes():
    runs = sweeps.load("each-alone").runs()
    changed = [{k: r[k] for k, ideal in IDEAL.items() if r[k] != ideal} for r in runs]
    assert changed == [
        {},
        {"plant.sensor_noise": 1e-4},
        {"plant.rolling_ratio": 0.49},
        {"plant.rolling_ratio": 0.51},
        {"plant.motor_lag": 0.01},
        {"plant.motor_lag": 0.01},
        {"plant.sensor_delay": 1},
    ]
    assert [r["controller.motor_lag"] for r in runs] == [0, 0, 0, 0, 0.01, 0, 0]  # told, then not told


def test_the_builtin_lag_mismatch_sweep_crosses_true_and_assumed_lag():
    runs = sweeps.load("lag-mismatch").runs()
    assert len({(r["plant.motor_lag"], r["controller.motor_lag"]) for r in runs}) == len(runs) == 36
    assert all(r["controller.max_restarts"] == 5 for r in runs)


def test_the_table_shows_the_settings_that_differ_and_the_metrics():
    rows = [
        dict(
            run=k,
            **{"plant.motor_lag": lag, "plant.xb0": 0.03},
            converged=True,
            final_chi=1e-7 * (k + 1),
            band=1e-6,
            t_band=9.5,
            switches=1,
            restarts=0,
            holding=False,
            min_margin=0.7,
            left_board=False,
            error="",
        )
        for k, lag in enumerate((0.0, 0.01))
    ]
    lines = sweeps.table_lines(rows)
    assert lines[0].startswith("| run | plant.motor_lag | converged | final_chi |") and "plant.xb0" not in lines[0]
    assert lines[3] == "| 1 | 0.01 | True | 2e-07 | 1e-06 | 9.5 | 1 | 0 | False | 0.7 | False |"


def test_normal_axes_are_seeded_draws_of_the_given_mean_and_deviation(tmp_path):
    f = tmp_path / "n.toml"
    f.write_text('[sweep]\nsamples = 4000\nseed = 3\n[axes]\n"controller.q_goal_w" = { normal = [0.5, 2.0] }\n')
    draws = np.array([r["controller.q_goal_w"] for r in sweeps.load(f).runs()])
    assert abs(draws.mean() - 0.5) < 4 * 2.0 / np.sqrt(4000) and abs(draws.std() / 2.0 - 1) < 0.05
    assert list(draws) == [r["controller.q_goal_w"] for r in sweeps.load(f).runs()]


def test_the_builtin_orientation_sweep_draws_100_goals_uniform_on_so3_in_each_mode():
    runs = sweeps.load("orientation").runs()
    assert [r["controller.orientation_mode"] for r in runs] == [2] * 100 + [1] * 100
    q = np.array([[r[f"controller.q_goal_{c}"] for c in "wxyz"] for r in runs])
    q /= np.linalg.norm(q, axis=1)[:, None]
    assert abs(np.abs(q[:, 0]).mean() - 4 / (3 * np.pi)) < 0.05  # E|w| of a uniform unit quaternion: 4 / (3 pi)


def test_the_summary_reports_each_orientation_mode_apart_and_skips_failed_runs():
    base = dict(
        converged=True,
        t_1e6=10.0,
        switches=1,
        min_margin=0.7,
        band=5e-7,
        restarts=1,
        holding=False,
        left_board=False,
        error="",
    )
    rows = [
        dict(base, run=0, orientation_mode=2, orientation_error=0.002, tilt_error=0.001, t_converged=10.5),
        dict(base, run=1, orientation_mode=2, orientation_error=0.004, tilt_error=0.002, t_converged=11.0),
        dict(base, run=2, orientation_mode=1, orientation_error=40.0, tilt_error=0.003, t_converged=10.2),
        dict(base, run=3, converged=False, orientation_mode=math.nan, error="RuntimeError: x"),
    ]
    lines = sweeps.summary_lines(rows)
    assert (
        "orientation_mode 2 (attitude): 2/2 converged   final orientation error: median 0.003 deg, worst 0.004 deg"
        "   converged from: median 10.75 s, worst 11.00 s"
    ) in lines
    assert any(
        line.startswith("orientation_mode 1 (tilt): 1/1 converged   final tilt error: median 0.003 deg")
        for line in lines
    )


def test_an_integers_axis_draws_seeded_whole_numbers_with_both_ends_included(tmp_path):
    f = tmp_path / "seeds.toml"
    f.write_text(
        '[sweep]\nname = "seeds"\nsamples = 400\nseed = 3\n[axes]\n"plant.sensor_seed" = { integers = [1, 4] }\n'
    )
    runs = sweeps.load(f).runs()
    seeds = [r["plant.sensor_seed"] for r in runs]
    assert all(type(s) is int for s in seeds) and set(seeds) == {1, 2, 3, 4}
    assert seeds == [r["plant.sensor_seed"] for r in sweeps.load(f).runs()]  # seeded


@pytest.mark.parametrize("spec", ["[1.5, 4]", "[4, 1]", "[1]", '["a", 2]'])
def test_an_integers_axis_that_is_not_two_whole_numbers_is_refused(tmp_path, spec):
    f = tmp_path / "bad.toml"
    f.write_text(f'[sweep]\nname = "bad"\n[axes]\n"plant.sensor_seed" = {{ integers = {spec} }}\n')
    with pytest.raises(sweeps.SweepError, match="integers must be \\[low, high\\], whole numbers"):
        sweeps.load(f)


@pytest.mark.parametrize(
    "kind, spec, rule",
    [
        ("uniform", "[0.02, 0.01]", "low <= high"),
        ("uniform", '["a", "b"]', "finite"),  # (strings compared as text before)
        ("uniform", "[0.0, inf]", "finite"),
        ("uniform", "[true, 1.0]", "finite"),
        ("normal", "[0.0, -1.0]", "the deviation >= 0"),
        ("normal", "[nan, 1.0]", "finite"),
        ("integers", "[true, 2]", "whole numbers"),
    ],
)
def test_every_random_axis_takes_two_finite_numbers_that_keep_its_rule(tmp_path, kind, spec, rule):
    f = tmp_path / "bad.toml"
    f.write_text(f'[axes]\n"plant.xb0" = {{ {kind} = {spec} }}\n')
    with pytest.raises(sweeps.SweepError, match=f"axis 'plant.xb0': {kind} must be .*{re.escape(rule)}"):
        sweeps.load(f)


def test_the_metrics_of_a_run_are_its_summarys_under_the_names_metrics_lists(paper_run):
    from ballplate.analysis.results import summarise

    s = summarise(paper_run.trajectory.columns, paper_run.trajectory.data, (0.0, 0.35))
    m = sweeps.summary_metrics(s)
    assert list(m) == [k for k in sweeps.METRICS if k not in sweeps.RUN_METRICS]
    assert m["peak_q3_dot"] == s.peak_joint_speeds[2] and m["final_chi"] == s.final_chi
