"""The arm animation: a valid GIF with the expected frames and size, the arm in the pixels where its
links project, drawn points equal to forward kinematics, the 3D view's data, `armtune animate`."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from PIL import Image

from armtune.errors import ConfigError
from armtune.plotting.animation import (
    animate_run,
    arm_points,
    arm_scene,
    render_frame,
    write_animation,
)
from armtune.robot import xarm6
from armtune.robot.kinematics import fk
from armtune.robot.pinocchio import link_poses


@pytest.fixture(scope="module")
def motion():
    robot = xarm6()
    t = np.linspace(0.0, 2.0, 201)
    ready = robot.configurations["ready"]
    q_ref = ready + 0.4 * np.sin(np.outer(t, [1.0, 0.7, 0.5, 1.3, 0.9, 2.0]))
    q = q_ref + 0.05 * np.sin(3 * t)[:, None]
    return robot, t, q, q_ref


def test_drawn_points_are_forward_kinematics(motion):
    robot, t, q, _ = motion
    pts = arm_points(robot, q[::50])
    for k, qk in enumerate(q[::50]):
        np.testing.assert_allclose(pts[k, -1], fk(robot, qk)[:3, 3], atol=1e-14)
        np.testing.assert_allclose(pts[k, 1:-1], link_poses(robot, qk)[:, :3, 3], atol=1e-14)
        np.testing.assert_allclose(pts[k, 0], robot.base[:3, 3], atol=0)
    scene = arm_scene(robot, t, q, stride=50)
    np.testing.assert_allclose(scene.path, [fk(robot, qk)[:3, 3] for qk in q[::50]], atol=1e-14)


def test_gif_has_the_expected_frames_and_size(motion, tmp_path):
    robot, t, q, q_ref = motion
    path = animate_run(robot, t, q, q_ref, tmp_path / "a.gif", fps=10, stride=20, size=(200, 160))
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.size == (200, 160)
        assert im.n_frames == int(np.ceil(len(t) / 20)) == 11
        assert im.info["duration"] == pytest.approx(100, abs=1)
    view = json.loads((tmp_path / "view3d.json").read_text())
    assert len(view["t"]) == 11 and np.shape(view["points"]) == (11, 8, 3)
    np.testing.assert_allclose(view["points"][3][-1], fk(robot, q[60])[:3, 3], atol=1e-4)
    np.testing.assert_allclose(view["ghost"][3][-1], fk(robot, q_ref[60])[:3, 3], atol=1e-4)


def _is_arm(rgb: np.ndarray) -> np.ndarray:
    """Pixels of the arm's blue (or its darker joint discs), not the grey ghost or the orange path."""
    c = rgb.astype(float) / 255
    return (c[..., 2] - c[..., 0] > 0.25) & (c[..., 2] > 0.25)


def test_a_frame_shows_the_arm_along_its_projected_links(motion):
    robot, t, q, q_ref = motion
    scene = arm_scene(robot, t, q, q_ref, stride=25, size=240)
    for i in (0, 4, scene.frames - 1):
        rgb = render_frame(scene, i)
        assert rgb.shape == (240, 240, 3)
        arm = _is_arm(rgb)
        px = scene.pixels(scene.points[i])
        checked = 0
        for a, b in itertools.pairwise(px):
            if np.hypot(*(b - a)) < 3:
                continue
            for s in np.linspace(0.1, 0.9, 9):
                col, row = np.round(a + s * (b - a)).astype(int)
                assert arm[row, col], (i, a, b, s)
                checked += 1
        assert checked >= 27
        assert 0.01 < arm.mean() < 0.3
        lo, hi = np.floor(px.min(axis=0)).astype(int) - 12, np.ceil(px.max(axis=0)).astype(int) + 12
        outside = arm.copy()
        outside[max(lo[1], 0) : hi[1], max(lo[0], 0) : hi[0]] = False
        assert not outside.any()


def test_the_arm_moves_between_frames(motion):
    robot, t, q, q_ref = motion
    scene = arm_scene(robot, t, q, q_ref, stride=100, size=160)
    a, b = _is_arm(render_frame(scene, 0)), _is_arm(render_frame(scene, 2))
    assert np.mean(a != b) > 0.01


def test_bad_options_are_config_errors(motion, tmp_path):
    robot, t, q, q_ref = motion
    with pytest.raises(ConfigError, match="stride must be a positive integer"):
        arm_scene(robot, t, q, stride=0)
    with pytest.raises(ConfigError, match="size must be whole pixels"):
        arm_scene(robot, t, q, size=8)
    with pytest.raises(ConfigError, match="q_ref must have the shape of q"):
        arm_scene(robot, t, q, q_ref[:5])
    scene = arm_scene(robot, t, q, stride=100, size=64)
    with pytest.raises(ConfigError, match="fps must be a number"):
        write_animation(scene, tmp_path / "x.gif", fps=0)
    with pytest.raises(ConfigError, match=r"must end in \.gif or \.mp4"):
        write_animation(scene, tmp_path / "x.avi")


# --- armtune animate --------------------------------------------------------------------------
def _table4_folder(folder, motion):
    """A Table 4 results folder as run_table4 and the runner write it: series.npz and config.toml."""
    from armtune.experiments.registry import shipped_config, to_toml

    _, t, q, q_ref = motion
    folder.mkdir()
    (folder / "config.toml").write_text(to_toml(shipped_config("table4")))
    series = {"t": t, "q_ref": q_ref, "PD_q": q, "fuzzy_PD_q": q, "DBO_fuzzy_PD_q": 0.5 * (q + q_ref)}
    np.savez_compressed(folder / "series.npz", **series)
    return folder


def test_cli_animate_writes_the_gif_and_the_view(motion, tmp_path):
    from typer.testing import CliRunner

    from armtune.cli import app

    folder = _table4_folder(tmp_path / "t4", motion)
    result = CliRunner().invoke(
        app, ["animate", str(folder), "--stride", "50", "--size", "120", "--fps", "5"]
    )
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(folder / "animation.gif")
    with Image.open(folder / "animation.gif") as im:
        assert (im.n_frames, im.size) == (5, (120, 120))
    robot, _, q, q_ref = motion
    view = json.loads((folder / "view3d.json").read_text())
    np.testing.assert_allclose(
        view["points"][2][-1], fk(robot, 0.5 * (q[100] + q_ref[100]))[:3, 3], atol=1e-4
    )
    out = tmp_path / "pd.gif"
    result = CliRunner().invoke(
        app, ["animate", str(folder), "--run", "PD", "--stride", "100", "--out", str(out)]
    )
    assert result.exit_code == 0 and Image.open(out).n_frames == 3


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--run", "LQR"], "has no run 'LQR'; runs recorded: DBO-fuzzy-PD, PD, fuzzy-PD"),
        (["--fps", "0"], "fps must be a number in (0, 100]"),
        (["--size", "4"], "size must be whole pixels"),
        (["--out", "x.avi"], "must end in .gif or .mp4"),
    ],
)
def test_cli_animate_bad_input_is_one_line_and_status_2(motion, tmp_path, args, message):
    from typer.testing import CliRunner

    from armtune.cli import app

    folder = _table4_folder(tmp_path / "t4", motion)
    result = CliRunner().invoke(app, ["animate", str(folder), "--stride", "100", *args])
    assert result.exit_code == 2, result.output
    assert message in result.output.replace("\n", " ")
    assert "Traceback" not in result.output


def test_cli_animate_folder_without_series_is_a_results_error(tmp_path):
    from typer.testing import CliRunner

    from armtune.cli import app

    (tmp_path / "ilc").mkdir()
    (tmp_path / "ilc" / "config.toml").write_text('experiment = "ilc-v1"\n')
    result = CliRunner().invoke(app, ["animate", str(tmp_path / "ilc")])
    assert result.exit_code == 2 and "has no series.npz" in result.output
    result = CliRunner().invoke(app, ["animate", str(tmp_path / "nope")])
    assert result.exit_code == 2 and "does not exist" in result.output


def test_mp4_needs_imageio_ffmpeg_or_says_so(motion, tmp_path, monkeypatch):
    import builtins

    robot, t, q, q_ref = motion
    scene = arm_scene(robot, t, q, q_ref, stride=20, size=96)
    real_import = builtins.__import__

    def no_ffmpeg(name, *args, **kwargs):
        if name == "imageio_ffmpeg":
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    with monkeypatch.context() as m:
        m.setattr(builtins, "__import__", no_ffmpeg)
        with pytest.raises(ConfigError, match=r"MP4 needs the imageio-ffmpeg package"):
            write_animation(scene, tmp_path / "a.mp4")


def test_mp4_when_imageio_ffmpeg_is_installed(motion, tmp_path):
    ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="MP4 is optional: pip install imageio-ffmpeg")
    import subprocess

    robot, t, q, q_ref = motion
    scene = arm_scene(robot, t, q, q_ref, stride=20, size=96)
    path = write_animation(scene, tmp_path / "a.mp4", fps=10)
    probe = subprocess.run([ffmpeg.get_ffmpeg_exe(), "-i", str(path)], capture_output=True, text=True)
    assert "Video: h264" in probe.stderr and "96x96" in probe.stderr
    assert "Duration: 00:00:01.10" in probe.stderr


# --- URDF meshes (example-robot-data's UR5) ---------------------------------------------------
def _erd_robots():
    import sysconfig
    from pathlib import Path

    root = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
    if not root.is_dir():
        pytest.skip("example-robot-data is not installed (pip install example-robot-data, in the dev extras)")
    return root


@pytest.fixture(scope="module")
def ur5():
    from armtune.plotting.animation import urdf_link_meshes
    from armtune.robot import from_urdf

    urdf = _erd_robots() / "ur_description" / "urdf" / "ur5_robot.urdf"
    robot = from_urdf(urdf)
    t = np.linspace(0.0, 2.0, 201)
    q_ref = np.array([0.0, -1.2, 1.5, -1.8, -1.57, 0.0]) + 0.6 * np.sin(
        np.outer(t, [1, 0.7, 0.9, 1.1, 0.5, 2])
    )
    return urdf, robot, urdf_link_meshes(urdf, robot), t, q_ref + 0.05, q_ref


def test_urdf_meshes_are_placed_as_pinocchio_places_them(ur5):
    import pinocchio as pin
    from scipy.spatial import cKDTree

    urdf, robot, meshes, t, q, _ = ur5
    assert [m.body for m in meshes] == [0, 1, 2, 3, 4, 5, 6]
    share = _erd_robots().parent.parent
    model = pin.buildModelFromUrdf(str(urdf))
    geoms = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL, package_dirs=[str(share)])
    data, gdata = model.createData(), pin.GeometryData(geoms)
    scene = arm_scene(robot, t, q, stride=50, meshes=meshes)
    for i, k in enumerate(range(0, len(t), 50)):
        pin.forwardKinematics(model, data, q[k])
        pin.updateGeometryPlacements(model, data, geoms, gdata)
        for mesh, world, obj, oMg in zip(
            meshes, scene.mesh_points(i), geoms.geometryObjects, gdata.oMg, strict=True
        ):
            raw = np.asarray(obj.geometry.vertices()) * obj.meshScale
            truth = raw @ oMg.rotation.T + oMg.translation
            dist, _ = cKDTree(truth).query(world)
            assert dist.max() < 1e-9, mesh.name
            assert len(world) >= 50


def test_a_frame_shows_every_mesh_link(ur5):
    _, robot, meshes, t, q, q_ref = ur5
    scene = arm_scene(robot, t, q, q_ref, stride=40, size=240, meshes=meshes)
    for i in (0, scene.frames - 1):
        arm = _is_arm(render_frame(scene, i))
        for world in scene.mesh_points(i):
            col, row = np.round(scene.pixels(world.mean(axis=0))).astype(int)
            assert arm[row, col]
        assert 0.02 < arm.mean() < 0.5


def test_animate_a_urdf_arm_from_its_results_folder_with_meshes(ur5, tmp_path):
    from armtune.experiments.registry import shipped_config, to_toml
    from armtune.results.animate import animate_results

    urdf, _, _, t, q, q_ref = ur5
    folder = tmp_path / "ur5"
    folder.mkdir()
    toml = to_toml(shipped_config("table4")).replace('name = "xarm6"', f'name = "{urdf}"', 1)
    assert str(urdf) in toml
    (folder / "config.toml").write_text(toml)
    np.savez_compressed(folder / "series.npz", t=t, q_ref=q_ref, DBO_fuzzy_PD_q=q)
    path = animate_results(folder, stride=100, size=100)
    assert Image.open(path).n_frames == 3
    view = json.loads((folder / "view3d.json").read_text())
    assert [m["body"] for m in view["meshes"]] == [0, 1, 2, 3, 4, 5, 6]
    assert np.shape(view["poses"]) == (3, 7, 3, 4)


def test_unreadable_meshes_fall_back_to_capsules_with_a_warning(ur5, tmp_path):
    from armtune.results.animate import link_meshes

    urdf, robot, *_ = ur5
    broken = tmp_path / "ur5.urdf"
    broken.write_text(urdf.read_text().replace("visual/base.dae", "visual/missing.dae"))
    with pytest.warns(UserWarning, match=r"ur5\.urdf.*visual meshes cannot be read.*drawn as capsules"):
        assert link_meshes(broken, robot) == ()
    assert link_meshes("xarm6", robot) == ()
