"""Figures and recordings a person can read (the new-user defects)."""

import os
import subprocess
import sys

import matplotlib.pyplot as plt
import numpy as np
import pytest

from drake_softcto.paper import layout as L
from drake_softcto.visualization import figures

RECORD = """
import numpy as np
import pytest
from drake_softcto.problem import config as cfg
from drake_softcto.visualization.meshcat import playback_html
c = cfg.load_config()
playback_html({path!r}, cfg.tool_parameters(c), cfg.pad_parameters(c),
              np.array([0.0, 0.1]), np.zeros((2, 7)))
"""


def test_a_recording_to_a_file_announces_no_server(tmp_path):
    path = tmp_path / "recording.html"
    done = subprocess.run([sys.executable, "-c", RECORD.format(path=str(
        path))], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "listening for connections" not in done.stderr
    assert path.stat().st_size > 100_000


def test_force_axes_show_plain_newtons_without_an_offset():
    t = np.linspace(0.0, 1.0, 11)
    x = np.zeros((11, L.NX))
    x[:, L.F] = [0.0, 0.0, 5.0]
    x[3, L.F.start + 2] += 1e-11  # a nearly constant force
    fig, axes = plt.subplots(3, 1)
    figures._force_axes(axes, t, x, x[:, L.F])
    fig.canvas.draw()
    assert axes[2].yaxis.get_major_formatter().get_offset() == ""
    plt.close(fig)


def test_stiffness_sweep_has_a_panel_per_task(tmp_path, monkeypatch):
    rows = [{"translational_stiffness": k,
             "position_wrench": {"normal_force_rmse_N": 0.1},
             "position_only": {"normal_force_rmse_N": 1.0}}
            for k in (500.0, 1000.0)]
    summaries = [{"task": t, "stiffness_sweep": rows}
                 for t in ("line", "circle", "eight")]
    seen = []
    monkeypatch.setattr(figures.plt, "close", seen.append)
    figures.stiffness_sweep_figure(summaries, tmp_path / "sweep.png")
    (fig,) = seen
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["line", "circle", "eight"]  # identical curves, all
    assert all(len(ax.lines) == 2 for ax in fig.axes)


def test_html_refused_before_solving_when_meshcat_is_disabled(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "drake_softcto", "plan", "--task", "line",
         "--html", "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120,
        env={**os.environ, "DRAKE_ALLOW_NETWORK": "none"})
    assert done.returncode == 2
    assert "DRAKE_ALLOW_NETWORK=meshcat" in done.stderr
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


class _Spy:
    """A Meshcat that records the arrows' animated transforms and scales
    (Drake's recording has no reader in Python) and forwards all else."""

    def __init__(self, meshcat):
        self._meshcat, self.poses, self.scales = meshcat, {}, {}

    def SetTransform(self, path, X, time_in_recording=None):
        if time_in_recording is not None:
            self.poses[(path, round(time_in_recording, 9))] = X
        self._meshcat.SetTransform(path, X, time_in_recording)

    def SetProperty(self, path, name, value, time_in_recording=None):
        if name == "scale":
            self.scales[(path, round(time_in_recording, 9))] = value
        self._meshcat.SetProperty(path, name, value, time_in_recording)

    def __getattr__(self, name):
        return getattr(self._meshcat, name)


def test_force_arrows_are_one_centimetre_per_newton_and_loop():
    """Every frame's arrow starts at the tip, points along the force and
    is |F| x 1 cm long; the recording repeats and plays on load."""
    from pydrake.geometry import Meshcat, MeshcatAnimation

    from drake_softcto.problem import config as cfg
    from drake_softcto.visualization import meshcat as mc

    c = cfg.load_config()
    meshcat = Meshcat()
    diagram, robot = mc.make_visual_diagram(meshcat, cfg.tool_parameters(c),
                                            cfg.pad_parameters(c))
    spy = _Spy(meshcat)
    times = np.linspace(0.0, 0.5, 6)
    tips = np.column_stack([0.5 + 0.01 * times, np.zeros(6), np.full(6, .1)])
    forces = np.column_stack([np.linspace(0, 2, 6), np.zeros(6),
                              np.linspace(1, 9, 6)])
    mc.record_playback(spy, diagram, robot, times, np.zeros((6, 7)),
                       tip_positions=tips, forces=forces, rate=10.0)
    checked = 0
    for (path, t), scale in spy.scales.items():
        i = int(np.searchsorted(times, t + 1e-9, side="right")) - 1
        F = forces[i]
        length = scale[2]
        assert scale[:2] == [1.0, 1.0]
        assert length == pytest.approx(0.01 * np.linalg.norm(F))
        X = spy.poses[(path, t)]
        axis = X.rotation().matrix()[:, 2]
        np.testing.assert_allclose(axis, F / np.linalg.norm(F), atol=1e-12)
        # The cylinder's centre is half its length from the tip.
        np.testing.assert_allclose(X.translation() - 0.5 * length * axis,
                                   tips[i], atol=1e-12)
        checked += 1
    assert checked == 6
    recording = meshcat.get_mutable_recording()
    assert recording.loop_mode() == MeshcatAnimation.LoopMode.kLoopRepeat
    assert recording.repetitions() >= 1000 and recording.autoplay()
    assert "1 cm per N" in mc._ARROW
