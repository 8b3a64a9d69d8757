"""Figures and recordings a person can read (the new-user defects)."""

import os
import subprocess
import sys

import matplotlib.pyplot as plt
import numpy as np

from drake_softcto.robot import state_layout as L
from drake_softcto.visualization import figures

RECORD = """
import numpy as np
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
