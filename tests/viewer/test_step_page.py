"""The 3-D step page: its scene from the model and the oracle, and what a real browser draws of it."""

from pathlib import Path

import numpy as np
import pytest

from pipeline import params
from pipeline.gait.walk import walk_step
from pipeline.robot.model import load_visual_model
from pipeline.viewer.browser import chromium, render
from pipeline.viewer.step_page import GREY, RED, judge, step_commands, write_step_page

ROOT = Path(__file__).resolve().parents[2]
FEASIBLE = (0.0, 0.2, 0.2, 0.2)  # a forward step of 20 cm (f > 0)
COLLIDING = (0.0, 0.2, 0.05, 0.05)  # landing on the support foot: the feet collide (f < 0)


@pytest.fixture(scope="module")
def steps():
    gait, oracle = params.gait_params(None), params.oracle_params(None)
    out = {}
    for name, step in (("feasible", FEASIBLE), ("colliding", COLLIDING)):
        traj = walk_step(np.array(step), gait)
        out[name] = (traj, judge(traj, oracle))
    return out, oracle


def _mesh_colors(commands):
    return {c["path"].split("/")[-2]: c["object"]["materials"][0]["color"] for c in commands
            if c["type"] == "set_object" and c["path"].startswith("/meshcat/robot/")}


def test_the_scene_has_every_mesh_and_marks_the_colliding_pair(steps):
    by_name, oracle = steps
    n_geometries = load_visual_model().ngeoms
    for name, (traj, verdict) in by_name.items():
        commands = step_commands(traj, verdict, oracle)
        colors = _mesh_colors(commands)
        assert len(colors) == n_geometries
        red = {k for k, c in colors.items() if c == RED}
        if name == "colliding":
            assert verdict.f < 0 and verdict.terms[2] < 0 and verdict.collision_distance < 0
            assert red == set(verdict.collision_pair) and {"leg_left_6_link_0", "leg_right_6_link_0"} & red
        else:
            assert verdict.f > 0 and not red and set(colors.values()) <= {GREY, 0xFF7F0E}
        animation = next(c for c in commands if c["type"] == "set_animation")
        assert len(animation["animations"]) == n_geometries + 2  # every mesh, the CoM and ZMP markers
        keys = animation["animations"][0]["clip"]["tracks"][0]["keys"]
        assert keys[-1]["time"] / 30.0 == pytest.approx(traj.duration, abs=1 / 30)  # frames at 30 fps span the step


@pytest.mark.slow
def test_a_real_browser_draws_the_robot_and_the_collision(steps, tmp_path):
    if chromium() is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")
    by_name, oracle = steps
    shots = ROOT / "reports" / "viewer"
    shots.mkdir(parents=True, exist_ok=True)
    red_pixels = {}
    for name, (traj, verdict) in by_name.items():
        page, _ = write_step_page(traj, tmp_path / f"{name}.html", oracle)
        image, title, errors = render(page, shots / f"step_{name}.png")
        assert not errors, errors
        markers = 2 + int(verdict.zmp_margin.min() < 0)  # CoM, ZMP (and the ZMP's worst tick outside the polygon)
        assert title == f"blink step {traj.step[:2].round(2).tolist()} -> {traj.step[2:].round(2).tolist()} | " \
            f"meshes={load_visual_model().ngeoms + markers} | console_errors=0", title
        r, g, b = image[..., 0], image[..., 1], image[..., 2]
        grey = (np.abs(r - g) < 0.06) & (np.abs(g - b) < 0.06) & (r > 0.3) & (r < 0.95)  # the robot's grey
        assert grey.mean() > 0.01, f"{name}: only {grey.mean():.2%} of the picture is the robot"
        red_pixels[name] = int(((r > 0.6) & (g < 0.35) & (b < 0.35)).sum())
    # the colliding feet in red; the feasible page has only the x axis and the orange thighs' shadows in that range
    assert red_pixels["colliding"] > max(300, 3 * red_pixels["feasible"]), red_pixels


def test_screenshot_errors_are_one_line(tmp_path):
    if chromium() is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")
    page = tmp_path / "page.html"
    page.write_text("<html><head><title>t</title></head><body>x</body></html>")
    with pytest.raises(ValueError, match="is a folder"):
        render(page, tmp_path)
