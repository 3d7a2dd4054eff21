"""Animations and run reports: files that open, frames that show the library's geometry."""

import math
import re
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from ballplate.analysis import animate as anim
from ballplate.analysis import results, runs
from ballplate.analysis.animate import animate_csv
from ballplate.analysis.plot import read_run_csv
from ballplate.analysis.report import write_report
from ballplate.cosim.csvout import format_rows, header_line
from ballplate.model.pantograph import Geometry
from helpers.systems import paper_system

G, GOAL, W = Geometry(), (0.0, 0.35), 0.15
FPS, SPEED = 10.0, 1.0


@pytest.fixture(scope="module")
def run_csv(fmus, tmp_path_factory):
    """A 2 s run of the paper case through our master, with its run information beside it."""
    sc = paper_system(fmus)
    csv = tmp_path_factory.mktemp("anim") / "short.csv"
    runs.run_and_summarise(sc, sc.options(stop_time=2.0, csv=csv))
    return csv


def expected_frames(csv) -> int:
    _, data = read_run_csv(csv)
    return int(math.floor((data[-1, 0] - data[0, 0]) / SPEED * FPS + 1e-9)) + 1


def test_a_gif_opens_with_the_expected_frame_count_and_size(run_csv, tmp_path):
    a = animate_csv(run_csv, tmp_path / "a.gif", FPS, SPEED)
    with Image.open(a.path) as im:
        assert (im.n_frames, im.size) == (expected_frames(run_csv), anim.SIZE) == (21, (768, 672))
        assert im.info["duration"] == 100  # ms per frame at 10 fps


def test_an_mp4_opens_with_the_expected_frame_count_and_size(run_csv, tmp_path):
    import imageio_ffmpeg

    a = animate_csv(run_csv, tmp_path / "a.mp4", FPS, SPEED)
    reader = imageio_ffmpeg.read_frames(str(a.path))
    meta = next(reader)
    assert tuple(meta["size"]) == anim.SIZE and meta["fps"] == FPS
    assert sum(1 for _ in reader) == expected_frames(run_csv) == a.frames


def scene_of(csv):
    names, data = read_run_csv(csv)
    return anim.Scene(anim.Run.of(names, data), G, GOAL, W), names, data


@pytest.mark.parametrize("which", ["first", "last"])
def test_the_board_and_arms_in_a_frame_are_the_librarys_geometry(run_csv, which):
    scene, names, data = scene_of(run_csv)
    k = anim.frame_rows(scene.run.t, FPS, SPEED)[0 if which == "first" else -1]
    scene.render(k)
    row = dict(zip(names, data[k]))
    xe, ye, th = row["plant.xe"], row["plant.ye"], row["plant.theta_e"]
    c, s = math.cos(th), math.sin(th)
    corners = [
        (xe + c * u * W - s * v * W, ye + s * u * W + c * v * W) for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
    np.testing.assert_allclose(scene.board.get_xy()[:4], corners, atol=1e-9, rtol=0)
    for arm, root_x in ((scene.arm1, 0.0), (scene.arm2, G.d)):
        x, y = arm.get_data()
        assert (x[0], y[0]) == (root_x, 0.0)
        assert math.hypot(x[1] - x[0], y[1] - y[0]) == pytest.approx(G.l, abs=1e-12)  # proximal link
        assert math.hypot(x[2] - x[1], y[2] - y[1]) == pytest.approx(G.l, abs=1e-9)  # distal link
        assert (x[2], y[2]) == pytest.approx((xe, ye), abs=1e-9)  # meets at E
    ball = scene.ball.center
    assert ball == pytest.approx((row["plant.x_ball"], row["plant.y_ball"]), abs=1e-12)
    (x0, x1), (y0, y1) = scene.marker.get_data()  # the ball's body x axis, from the plant's quaternion
    ux, uy = anim.body_x_in_world(*(row[f"plant.ball_q{c}"] for c in "wxyz"))
    assert (x0, y0, x1 - x0, y1 - y0) == pytest.approx((*ball, anim.BALL_RADIUS * ux, anim.BALL_RADIUS * uy), abs=1e-12)


def test_a_run_with_quaternion_columns_gets_an_orientation_marker(run_csv, tmp_path):
    names, data = read_run_csv(run_csv)
    keep = [i for i, n in enumerate(names) if not n.startswith("plant.ball_q")]
    names, data = [names[i] for i in keep], data[:, keep]
    turn = np.linspace(0.0, math.pi, len(data))  # about the vertical: body x goes round
    quat = np.column_stack([np.cos(turn / 2), np.zeros_like(turn), np.zeros_like(turn), np.sin(turn / 2)])
    csv = tmp_path / "quat.csv"
    csv.write_text(
        header_line(names + [f"plant.ball_q{k}" for k in "wxyz"])
        + format_rows(np.hstack([data, quat]).ravel().tolist(), len(names) + 4)
    )
    scene, _, _ = scene_of(csv)
    k = len(data) // 2
    scene.render(k)
    (x0, x1), (y0, y1) = scene.marker.get_data()
    assert (x1 - x0, y1 - y0) == pytest.approx(
        (anim.BALL_RADIUS * math.cos(turn[k]), anim.BALL_RADIUS * math.sin(turn[k])), abs=1e-12
    )


def test_a_run_without_quaternion_columns_gets_no_orientation_marker(run_csv, tmp_path):
    names, data = read_run_csv(run_csv)
    keep = [i for i, n in enumerate(names) if not n.startswith("plant.ball_q")]
    csv = tmp_path / "plain.csv"
    csv.write_text(header_line([names[i] for i in keep]) + format_rows(data[:, keep].ravel().tolist(), len(keep)))
    scene, _, _ = scene_of(csv)
    scene.render(len(data) // 2)
    assert len(scene.marker.get_data()[0]) == 0


def test_a_csv_without_the_plant_outputs_is_one_clear_error(tmp_path):
    csv = tmp_path / "bad.csv"
    csv.write_text('"time","x"\n0,1\n1,2\n')
    with pytest.raises(anim.AnimationError, match="no column for q1"):
        anim.animate(csv, tmp_path / "bad.gif", G, GOAL, W)


def test_mp4_without_the_video_extra_names_the_extra(run_csv, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # as if not installed
    with pytest.raises(anim.AnimationError, match=r"ballplate\[video\]"):
        animate_csv(run_csv, tmp_path / "a.mp4", FPS, SPEED)


def test_the_report_is_self_contained_and_shows_the_summary_of_its_run(run_csv, tmp_path):
    page = write_report(run_csv, tmp_path / "report.html").read_text()
    names, data = read_run_csv(run_csv)
    s = results.summarise(names, data, GOAL)
    for value in (
        f"{s.peak_board_speed:.3f} m/s",
        f"{s.min_margin:.3f}",
        f"{s.final_chi:.3g}",
        "BallPlatePlant",
        "TimeStateController",
        "plant.xb_sensed -&gt; controller.xb",
    ):
        assert value in page, value
    assert re.search(rf"<td>phase switches</td><td>{s.switches}</td>", page)
    sources = re.findall(r"src='([^']{0,40})", page)
    assert sources and all(src.startswith("data:image/") for src in sources)  # nothing fetched at view time
    assert "http://" not in page and "https://" not in page


def test_animate_and_report_from_the_command_line(run_csv, tmp_path):
    out = tmp_path / "cli.gif"
    proc = subprocess.run(
        [sys.executable, "-m", "ballplate", "animate", str(run_csv), "--out", str(out), "--fps", "5"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "11 frames" in proc.stdout and Image.open(out).n_frames == 11


def test_the_ball_is_drawn_at_the_plants_ball_radius_from_the_run_information(run_csv, tmp_path, monkeypatch):
    import json
    import shutil

    from ballplate.analysis import animate as animate_module
    from ballplate.analysis.runinfo import info_path

    csv = tmp_path / "big.csv"
    shutil.copyfile(run_csv, csv)
    info = json.loads(info_path(run_csv).read_text())
    next(c for c in info["components"] if c["name"] == "plant")["start"]["ball_radius"] = 0.035
    info_path(csv).write_text(json.dumps(info))
    drawn = []
    monkeypatch.setattr(animate_module, "animate", lambda *args, **kwargs: drawn.append(args[7]))  # ball_radius
    animate_csv(csv, tmp_path / "big.gif", FPS, SPEED)
    animate_csv(run_csv, tmp_path / "default.gif", FPS, SPEED)
    assert drawn == [0.035, anim.BALL_RADIUS]


def test_the_attitude_inset_draws_the_balls_body_axes_and_the_goals_dashed(run_csv):
    names, data = read_run_csv(run_csv)
    goal = (math.cos(0.4), 0.0, math.sin(0.4), 0.0)
    scene = anim.Scene(anim.Run.of(names, data), Geometry(), (0.0, 0.35), 0.15, attitude_goal=goal)
    k = len(data) // 2
    scene.render(k)
    tips = anim.body_axes(anim.Run.of(names, data).quaternion[k]) @ anim.VIEW.T
    for line, tip in zip(scene.axes_lines, tips):
        assert tuple(line.get_data()[0]) == (0.0, tip[0]) and tuple(line.get_data()[1]) == (0.0, tip[1])
    dashed = [ln for ln in scene.inset.get_lines() if ln.get_linestyle() == "--"]
    goal_tips = anim.body_axes(goal) @ anim.VIEW.T
    assert [tuple(ln.get_data()[0]) for ln in dashed] == [(0.0, t[0]) for t in goal_tips]
    assert "orientation error" in scene.caption.get_text()


def test_without_a_goal_orientation_the_inset_has_no_goal_axes(run_csv):
    names, data = read_run_csv(run_csv)
    scene = anim.Scene(anim.Run.of(names, data), Geometry(), (0.0, 0.35), 0.15)
    assert not [ln for ln in scene.inset.get_lines() if ln.get_linestyle() == "--"]
    scene.render(3)
    assert "orientation error" not in scene.caption.get_text()


def _chromium() -> str | None:
    import shutil

    return next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)


CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.mark.skipif(
    _chromium() is None, reason="no Chromium on this machine (Debian: apt-get install chromium; `.ci/run` installs it)"
)
def test_the_report_shows_every_embedded_image_decoded_in_a_real_browser(run_csv, tmp_path):
    page = write_report(run_csv, tmp_path / "report.html").read_text()
    n_images = page.count("<img ")
    probe = (
        "<script>window.addEventListener('load', () => { const i = [...document.images];"
        " document.title = 'decoded ' + i.filter(x => x.complete && x.naturalWidth > 0).length + ' of ' + i.length;"
        " });</script></body>"
    )
    (tmp_path / "probe.html").write_text(page.replace("</body>", probe))

    def chromium(*args):
        return subprocess.run(
            [_chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}", *args],
            capture_output=True,
            text=True,
            timeout=120,
        )

    dom = chromium("--virtual-time-budget=10000", "--dump-dom", (tmp_path / "probe.html").as_uri()).stdout
    assert n_images >= 2 and f"<title>decoded {n_images} of {n_images}</title>" in dom
    shot = tmp_path / "shot.png"
    chromium("--window-size=1200,1600", f"--screenshot={shot}", (tmp_path / "report.html").as_uri())
    with Image.open(shot) as im:
        assert len(im.convert("L").getcolors(maxcolors=1 << 16) or range(1 << 16)) > 50  # drawn, not blank
